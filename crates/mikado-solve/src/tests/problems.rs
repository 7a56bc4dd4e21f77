//! Small analytic test problems.

use crate::Problem;

/// The bits of each value (for comparisons that must be exact, `-0.0` against `0.0` included).
pub fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|a| a.to_bits()).collect()
}

/// A chain of nonlinear springs on a line: unknown `i` is the position of node `i`; spring `b`
/// joins nodes `b` and `b+1` with energy `½ k u² + ¼ c u⁴`, `u = x_{b+1} − x_b` (stiffening for
/// `c > 0`). Force `k u + c u³`.
pub struct SpringChain {
    pub dofs: Vec<[usize; 2]>,
    pub k: f64,
    pub c: f64,
}

impl SpringChain {
    pub fn new(n_springs: usize, k: f64, c: f64) -> Self {
        Self {
            dofs: (0..n_springs).map(|b| [b, b + 1]).collect(),
            k,
            c,
        }
    }
    pub fn force(&self, u: f64) -> f64 {
        self.k * u + self.c * u * u * u
    }
}

impl Problem for SpringChain {
    fn n_dofs(&self) -> usize {
        self.dofs.len() + 1
    }
    fn n_blocks(&self) -> usize {
        self.dofs.len()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.dofs[b]
    }
    fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
        let [i, j] = self.dofs[b];
        let u = x[j] - x[i];
        let f = self.force(u);
        let k = self.k + 3.0 * self.c * u * u;
        if let Some(g) = g {
            g[0] = -f;
            g[1] = f;
        }
        if let Some(h) = h {
            h.copy_from_slice(&[k, -k, -k, k]);
        }
        0.5 * self.k * u * u + 0.25 * self.c * u.powi(4)
    }
}

/// A deterministic pseudo-random generator (SplitMix64) so that tests need no RNG crate.
pub struct Mix(pub u64);

impl Mix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    pub fn sym(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// Random blocks over `n` unknowns: block `b` has `k_b ∈ [1, 6]` distinct unknowns and energy
/// `E_b = ½ yᵀ A_b y + ¼ c_b (Σ y)⁴ − a_b·y` with `y = x_local`, `A_b = B Bᵀ + 0.1 I` (SPD).
/// The sum is strictly convex, so it has one minimiser.
pub struct RandomBlocks {
    pub n: usize,
    pub dofs: Vec<Vec<usize>>,
    pub a: Vec<Vec<f64>>,
    pub lin: Vec<Vec<f64>>,
    pub c: Vec<f64>,
}

impl RandomBlocks {
    pub fn new(n: usize, n_blocks: usize, seed: u64) -> Self {
        let mut r = Mix(seed);
        let mut dofs = Vec::new();
        let mut a = Vec::new();
        let mut lin = Vec::new();
        let mut c = Vec::new();
        for _ in 0..n_blocks {
            let k = 1 + r.below(6.min(n));
            let mut d: Vec<usize> = Vec::new();
            while d.len() < k {
                let i = r.below(n);
                if !d.contains(&i) {
                    d.push(i);
                }
            }
            let bm: Vec<f64> = (0..k * k).map(|_| r.sym()).collect();
            let mut am = vec![0.0; k * k];
            for i in 0..k {
                for j in 0..k {
                    let mut s = if i == j { 0.1 } else { 0.0 };
                    for l in 0..k {
                        s += bm[i + l * k] * bm[j + l * k];
                    }
                    am[i + j * k] = s;
                }
            }
            lin.push((0..k).map(|_| r.sym()).collect());
            c.push(0.5 * (r.sym() + 1.0));
            a.push(am);
            dofs.push(d);
        }
        Self { n, dofs, a, lin, c }
    }
}

impl Problem for RandomBlocks {
    fn n_dofs(&self) -> usize {
        self.n
    }
    fn n_blocks(&self) -> usize {
        self.dofs.len()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.dofs[b]
    }
    fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
        let d = &self.dofs[b];
        let k = d.len();
        let a = &self.a[b];
        let y: Vec<f64> = d.iter().map(|&i| x[i]).collect();
        let s: f64 = y.iter().sum();
        let c = self.c[b];
        let mut e = 0.25 * c * s.powi(4);
        let mut ay = vec![0.0; k];
        for i in 0..k {
            for j in 0..k {
                ay[i] += a[i + j * k] * y[j];
            }
            e += 0.5 * y[i] * ay[i] - self.lin[b][i] * y[i];
        }
        if let Some(g) = g {
            for i in 0..k {
                g[i] = ay[i] - self.lin[b][i] + c * s.powi(3);
            }
        }
        if let Some(h) = h {
            for i in 0..k * k {
                h[i] = a[i] + 3.0 * c * s * s;
            }
        }
        e
    }
}

/// Chained Rosenbrock: `E = Σ_i (1 − x_i)² + 100 (x_{i+1} − x_i²)²`; minimiser all ones;
/// the Hessian is indefinite in parts of the domain (e.g. near `x_i² > x_{i+1} + 1/200`).
pub struct Rosenbrock {
    pub dofs: Vec<[usize; 2]>,
}

impl Rosenbrock {
    pub fn new(n: usize) -> Self {
        Self {
            dofs: (0..n - 1).map(|b| [b, b + 1]).collect(),
        }
    }
}

impl Problem for Rosenbrock {
    fn n_dofs(&self) -> usize {
        self.dofs.len() + 1
    }
    fn n_blocks(&self) -> usize {
        self.dofs.len()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.dofs[b]
    }
    fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
        let [i, j] = self.dofs[b];
        let (p, q) = (x[i], x[j]);
        let w = q - p * p;
        if let Some(g) = g {
            g[0] = -2.0 * (1.0 - p) - 400.0 * p * w;
            g[1] = 200.0 * w;
        }
        if let Some(h) = h {
            let hpp = 2.0 - 400.0 * w + 800.0 * p * p;
            let hpq = -400.0 * p;
            h.copy_from_slice(&[hpp, hpq, hpq, 200.0]);
        }
        (1.0 - p).powi(2) + 100.0 * w * w
    }
}

/// The double well `¼ (v² − 1)²` of one unknown, with its gradient and Hessian (minima at ±1).
fn double_well(v: f64, g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
    if let Some(g) = g {
        g[0] = v * (v * v - 1.0);
    }
    if let Some(h) = h {
        h[0] = 3.0 * v * v - 1.0;
    }
    0.25 * (v * v - 1.0).powi(2)
}

/// A linear spring `½ k u²` of stretch `u = x_j − x_i` between two unknowns `[i, j]`.
fn linear_spring(k: f64, u: f64, g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
    if let Some(g) = g {
        g[0] = -k * u;
        g[1] = k * u;
    }
    if let Some(h) = h {
        h.copy_from_slice(&[k, -k, -k, k]);
    }
    0.5 * k * u * u
}

/// A chain of double wells coupled by springs: `E = Σ_i ¼ (x_i² − 1)² + Σ_i ½ κ (x_{i+1} − x_i)²`.
/// At `x = 0` the Hessian is `−I + κ L` (indefinite for small κ); minima near `x = ±1`.
pub struct DoubleWells {
    pub n: usize,
    pub kappa: f64,
    pub dofs: Vec<Vec<usize>>,
}

impl DoubleWells {
    pub fn new(n: usize, kappa: f64) -> Self {
        let mut dofs: Vec<Vec<usize>> = (0..n).map(|i| vec![i]).collect();
        dofs.extend((0..n - 1).map(|i| vec![i, i + 1]));
        Self { n, kappa, dofs }
    }
}

impl Problem for DoubleWells {
    fn n_dofs(&self) -> usize {
        self.n
    }
    fn n_blocks(&self) -> usize {
        self.dofs.len()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.dofs[b]
    }
    fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
        if b < self.n {
            double_well(x[b], g, h)
        } else {
            let i = b - self.n;
            linear_spring(self.kappa, x[i + 1] - x[i], g, h)
        }
    }
}

/// One unknown with `E = √(1 + x²)`: pure Newton maps `x → −x³` and diverges from `|x| > 1`.
pub struct Overshoot;

impl Problem for Overshoot {
    fn n_dofs(&self) -> usize {
        1
    }
    fn n_blocks(&self) -> usize {
        1
    }
    fn block_dofs(&self, _b: usize) -> &[usize] {
        &[0]
    }
    fn eval_block(
        &self,
        _b: usize,
        x: &[f64],
        g: Option<&mut [f64]>,
        h: Option<&mut [f64]>,
    ) -> f64 {
        let s = (1.0 + x[0] * x[0]).sqrt();
        if let Some(g) = g {
            g[0] = x[0] / s;
        }
        if let Some(h) = h {
            h[0] = 1.0 / (s * s * s);
        }
        s
    }
}

/// A softening spring between a fixed node 0 and node 1: force `u e^{−u}` (peak `1/e` at
/// `u = 1`), energy `1 − (1 + u) e^{−u}`, plus a linear spring `½ k_s x₁²`-free: only the one
/// block. Under a dead force `P > 1/e` there is no equilibrium.
pub struct Softening;

impl Problem for Softening {
    fn n_dofs(&self) -> usize {
        2
    }
    fn n_blocks(&self) -> usize {
        1
    }
    fn block_dofs(&self, _b: usize) -> &[usize] {
        &[0, 1]
    }
    fn eval_block(
        &self,
        _b: usize,
        x: &[f64],
        g: Option<&mut [f64]>,
        h: Option<&mut [f64]>,
    ) -> f64 {
        let u = x[1] - x[0];
        let ex = (-u).exp();
        let f = u * ex;
        let k = (1.0 - u) * ex;
        if let Some(g) = g {
            g[0] = -f;
            g[1] = f;
        }
        if let Some(h) = h {
            h.copy_from_slice(&[k, -k, -k, k]);
        }
        1.0 - (1.0 + u) * ex
    }
}

/// Returns NaN energy once `x₀` exceeds 1 (a broken element).
pub struct NanBeyondOne;

impl Problem for NanBeyondOne {
    fn n_dofs(&self) -> usize {
        1
    }
    fn n_blocks(&self) -> usize {
        1
    }
    fn block_dofs(&self, _b: usize) -> &[usize] {
        &[0]
    }
    fn eval_block(
        &self,
        _b: usize,
        x: &[f64],
        g: Option<&mut [f64]>,
        h: Option<&mut [f64]>,
    ) -> f64 {
        // E = ½ (x − 3)², but undefined beyond x = 1.
        let v = if x[0] > 1.0 { f64::NAN } else { x[0] };
        if let Some(g) = g {
            g[0] = v - 3.0;
        }
        if let Some(h) = h {
            h[0] = 1.0;
        }
        0.5 * (v - 3.0).powi(2)
    }
}

/// A point on a stiff ring: `E = K/2 (r − R)² + s (1 − cos(θ − θ*))` in Cartesian unknowns
/// `(x, y)`, `r`, `θ` its polar coordinates. With `K ≫ s` a Newton step along the ring's tangent
/// stretches the ring by `≈ t²/(2R)` and the line search must cut it; the retraction
/// `p ↦ p |p₀|/|p|` turns the step into a rotation instead. Minimum at `R (cos θ*, sin θ*)`.
pub struct StiffRing {
    pub k: f64,
    pub r: f64,
    pub s: f64,
    pub target: f64,
    pub retract: bool,
}

impl Problem for StiffRing {
    fn n_dofs(&self) -> usize {
        2
    }
    fn n_blocks(&self) -> usize {
        1
    }
    fn block_dofs(&self, _b: usize) -> &[usize] {
        &[0, 1]
    }
    fn eval_block(
        &self,
        _b: usize,
        p: &[f64],
        g: Option<&mut [f64]>,
        h: Option<&mut [f64]>,
    ) -> f64 {
        let (x, y) = (p[0], p[1]);
        let r = x.hypot(y);
        let th = y.atan2(x);
        let (sn, cs) = (th - self.target).sin_cos();
        let er = [x / r, y / r];
        let et = [-y / r, x / r];
        if let Some(g) = g {
            for i in 0..2 {
                g[i] = self.k * (r - self.r) * er[i] + self.s * sn * et[i] / r;
            }
        }
        if let Some(h) = h {
            let r4 = r.powi(4);
            let j = [
                [2.0 * x * y / r4, (y * y - x * x) / r4],
                [(y * y - x * x) / r4, -2.0 * x * y / r4],
            ];
            for a in 0..2 {
                for b in 0..2 {
                    h[a + 2 * b] = self.k * er[a] * er[b]
                        + self.k * (r - self.r) * et[a] * et[b] / r
                        + self.s * cs * et[a] * et[b] / (r * r)
                        + self.s * sn * j[a][b];
                }
            }
        }
        0.5 * self.k * (r - self.r).powi(2) + self.s * (1.0 - cs)
    }
    fn retract(&self, x0: &[f64], x: &mut [f64], free: &[bool]) -> bool {
        if !(self.retract && free[0] && free[1]) {
            return false;
        }
        let f = x0[0].hypot(x0[1]) / x[0].hypot(x[1]);
        x[0] *= f;
        x[1] *= f;
        true
    }
}

/// Bistable side arms on one hub: unknown 0 is a driver (prescribed by the tests), unknown 1 the
/// hub, tied to the driver by a stiff spring `K`; unknowns `2..2+m` are arms, each in a double
/// well `¼ (z² − 1)²` and tied to the hub by a soft spring `κ`. The arms are *local* unknowns
/// ([`Problem::local_unknowns`]): each one's only blocks are its well and its tie. For `κ = 0.1`
/// an arm's left well disappears once the hub passes `y ≈ 3.29` (the fold of
/// `z³ − z + κ (z − y) = 0`), so it snaps to the right well.
pub struct SnappingArms {
    pub m: usize,
    pub stiff: f64,
    pub kappa: f64,
    pub dofs: Vec<Vec<usize>>,
}

impl SnappingArms {
    pub fn new(m: usize, stiff: f64, kappa: f64) -> Self {
        let mut dofs = vec![vec![0, 1]];
        for j in 0..m {
            dofs.push(vec![2 + j]);
            dofs.push(vec![1, 2 + j]);
        }
        Self {
            m,
            stiff,
            kappa,
            dofs,
        }
    }
}

impl Problem for SnappingArms {
    fn n_dofs(&self) -> usize {
        2 + self.m
    }
    fn n_blocks(&self) -> usize {
        self.dofs.len()
    }
    fn block_dofs(&self, b: usize) -> &[usize] {
        &self.dofs[b]
    }
    fn local_unknowns(&self, mask: &mut [bool]) {
        mask[2..].iter_mut().for_each(|m| *m = true);
    }
    fn eval_block(&self, b: usize, x: &[f64], g: Option<&mut [f64]>, h: Option<&mut [f64]>) -> f64 {
        if b > 0 && b % 2 == 1 {
            return double_well(x[self.dofs[b][0]], g, h);
        }
        let k = if b == 0 { self.stiff } else { self.kappa };
        let [i, j] = [self.dofs[b][0], self.dofs[b][1]];
        linear_spring(k, x[j] - x[i], g, h)
    }
}

/// Two unknowns whose Jacobi-scaled tangent has a weakly negative eigenvalue at the origin:
/// `Π = ½ (1 + b) s² + ½ (1 − b) t² + ¼ c t⁴` with `s = (u + v)/√2`, `t = (u − v)/√2` and
/// `b = 1 + η`. Along `t` the curvature is `−η` (the unit diagonal `K_uu = K_vv = 1` at
/// `t = 0` makes that the scaled eigenvalue too), so the origin is a saddle and the minima are
/// at `s = 0`, `t = ±√(η/c)` with `Π = −η²/(4c)` — a segment just past its Euler load, whose
/// buckling mode is barely unstable.
pub struct WeakSaddle {
    pub eta: f64,
    pub c: f64,
}

impl WeakSaddle {
    /// `t` of the minima.
    pub fn t_min(&self) -> f64 {
        (self.eta / self.c).sqrt()
    }
    /// `(u, v)` at `s = 0` and the given `t`.
    pub fn at(t: f64) -> [f64; 2] {
        let r = std::f64::consts::FRAC_1_SQRT_2;
        [r * t, -r * t]
    }
}

impl Problem for WeakSaddle {
    fn n_dofs(&self) -> usize {
        2
    }
    fn n_blocks(&self) -> usize {
        1
    }
    fn block_dofs(&self, _b: usize) -> &[usize] {
        &[0, 1]
    }
    fn eval_block(
        &self,
        _b: usize,
        x: &[f64],
        g: Option<&mut [f64]>,
        h: Option<&mut [f64]>,
    ) -> f64 {
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let b = 1.0 + self.eta;
        let (s, t) = (r * (x[0] + x[1]), r * (x[0] - x[1]));
        let (ks, kt) = (1.0 + b, 1.0 - b + 3.0 * self.c * t * t);
        let (gs, gt) = (ks * s, (1.0 - b) * t + self.c * t * t * t);
        if let Some(g) = g {
            g[0] = r * (gs + gt);
            g[1] = r * (gs - gt);
        }
        if let Some(h) = h {
            // ∂²/∂u² = ½ (k_s + k_t), ∂²/∂u∂v = ½ (k_s − k_t).
            let (d, o) = (0.5 * (ks + kt), 0.5 * (ks - kt));
            h.copy_from_slice(&[d, o, o, d]);
        }
        0.5 * ks * s * s + 0.5 * (1.0 - b) * t * t + 0.25 * self.c * t.powi(4)
    }
}

/// A soft mode driven by a prescribed unknown `p` (unknown 2): two unknowns `w₁`, `w₂` coupled
/// stiffly in their difference and softly in their sum `s = w₁ + w₂`,
/// `Π = ½ k (w₁ − w₂)² + ½ ε (w₁² + w₂²) + ¼ a s⁴ − c p s + ½ p²`. At the origin the free
/// tangent's soft eigenvalue is `ε` against a unit diagonal (for `k = 1`), so the first-order
/// increment of `s` for a step `δp` is `2c δp/ε` — a mechanism at its instability, stiffened
/// only at fourth order. The equilibrium at `p` solves `ε s + 2a s³ = 2c p` with `w₁ = w₂`.
pub struct SoftMode {
    pub k: f64,
    pub eps: f64,
    pub a: f64,
    pub c: f64,
}

impl SoftMode {
    /// `s` at equilibrium for the prescribed `p` (Newton on the cubic, from above).
    pub fn s_eq(&self, p: f64) -> f64 {
        let mut s = (self.c * p / self.a).cbrt().max(1e-300) * 2.0;
        for _ in 0..200 {
            let f = self.eps * s + 2.0 * self.a * s.powi(3) - 2.0 * self.c * p;
            s -= f / (self.eps + 6.0 * self.a * s * s);
        }
        s
    }
}

impl Problem for SoftMode {
    fn n_dofs(&self) -> usize {
        3
    }
    fn n_blocks(&self) -> usize {
        1
    }
    fn block_dofs(&self, _b: usize) -> &[usize] {
        &[0, 1, 2]
    }
    fn eval_block(
        &self,
        _b: usize,
        x: &[f64],
        g: Option<&mut [f64]>,
        h: Option<&mut [f64]>,
    ) -> f64 {
        let Self { k, eps, a, c } = *self;
        let (w1, w2, p) = (x[0], x[1], x[2]);
        let (d, s) = (w1 - w2, w1 + w2);
        if let Some(g) = g {
            g[0] = k * d + eps * w1 + a * s.powi(3) - c * p;
            g[1] = -k * d + eps * w2 + a * s.powi(3) - c * p;
            g[2] = -c * s + p;
        }
        if let Some(h) = h {
            let q = 3.0 * a * s * s;
            h.copy_from_slice(&[
                k + eps + q,
                -k + q,
                -c,
                -k + q,
                k + eps + q,
                -c,
                -c,
                -c,
                1.0,
            ]);
        }
        0.5 * k * d * d + 0.5 * eps * (w1 * w1 + w2 * w2) + 0.25 * a * s.powi(4) - c * p * s
            + 0.5 * p * p
    }
}
