//! The scene-level description of the liquid ([`LiquidSpec`]) and the built liquid ([`Liquid`]).

use crate::incompressible::{plan_incompressible, AxisBc, IncompressiblePlan};
use crate::penalty::{area_fraction, check_bulk_modulus, check_diameter, PenaltyLiquid};
use crate::{LiquidError, ReferenceBox, THESIS_BULK_MODULUS};
use serde::{Deserialize, Serialize};

/// The default filament diameter `D`, in units of the filament length `L`: an actin filament is
/// about 7 nm thick, and the thesis's networks (4L × 4L boxes of 40 µm, Fig. 4.6) have
/// `L ≈ 10 µm`, so `D/L ≈ 7·10⁻⁴`. At `ρ̄ = 13` this gives `f = ρ̄ D/L ≈ 0.009`.
pub const DEFAULT_DIAMETER: f64 = 7e-4;

fn default_bulk_modulus() -> f64 {
    THESIS_BULK_MODULUS
}

fn default_diameter() -> f64 {
    DEFAULT_DIAMETER
}

/// Which liquid model fills the cell. Serialised internally tagged by `model`, e.g.
/// `{"model": "penalty", "bulk_modulus": 2.15e9, "diameter": 7e-4}`; unknown keys are rejected.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum LiquidModel {
    /// No liquid: the empty box of ch. 4.
    #[default]
    None,
    /// The penalty liquid of eq. 5.1–5.5 ([`PenaltyLiquid`]).
    Penalty {
        /// Bulk modulus `k`, units of `EA/L`, finite and `> 0`. Default
        /// [`THESIS_BULK_MODULUS`] = 2.15·10⁹.
        #[serde(default = "default_bulk_modulus")]
        bulk_modulus: f64,
        /// Filament diameter `D`, units of `L`, `≥ 0` with `f = N L D/(lx0 ly0) < 1`. Default
        /// [`DEFAULT_DIAMETER`].
        #[serde(default = "default_diameter")]
        diameter: f64,
    },
    /// Exact incompressibility `lx ly = lx0 ly0` ([`crate::incompressible`]).
    Incompressible {
        /// Filament diameter `D`, units of `L`: only used to report `f`; it has no effect on the
        /// mechanics, since the whole cell area is kept.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        diameter: Option<f64>,
    },
}

/// The liquid of a scene. Serialises as its [`LiquidModel`] (transparent), so a TOML scene reads
///
/// ```toml
/// [liquid]
/// model = "penalty"        # none | penalty | incompressible
/// bulk_modulus = 2.15e9    # units of EA/L
/// diameter = 7e-4          # units of L
/// ```
///
/// and the command line uses `--liquid none|penalty|incompressible`, `--bulk-modulus K`,
/// `--diameter D` ([`LiquidSpec::from_flags`]).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct LiquidSpec {
    /// The model and its parameters.
    pub model: LiquidModel,
}

impl LiquidSpec {
    /// No liquid.
    pub fn none() -> Self {
        Self {
            model: LiquidModel::None,
        }
    }

    /// A penalty liquid with bulk modulus `bulk_modulus` (units of `EA/L`) and filament diameter
    /// `diameter` (units of `L`). Not validated until [`validate`](Self::validate) or
    /// [`build`](Self::build).
    pub fn penalty(bulk_modulus: f64, diameter: f64) -> Self {
        Self {
            model: LiquidModel::Penalty {
                bulk_modulus,
                diameter,
            },
        }
    }

    /// Exact incompressibility.
    pub fn incompressible() -> Self {
        Self {
            model: LiquidModel::Incompressible { diameter: None },
        }
    }

    /// The model's name as the `--liquid` flag spells it: `none`, `penalty` or `incompressible`.
    pub fn name(&self) -> &'static str {
        match self.model {
            LiquidModel::None => "none",
            LiquidModel::Penalty { .. } => "penalty",
            LiquidModel::Incompressible { .. } => "incompressible",
        }
    }

    /// `true` for [`LiquidModel::None`].
    pub fn is_none(&self) -> bool {
        matches!(self.model, LiquidModel::None)
    }

    /// The spec from the command-line flags `--liquid NAME`, `--bulk-modulus K`, `--diameter D`.
    /// Missing values take the defaults ([`THESIS_BULK_MODULUS`], [`DEFAULT_DIAMETER`]); a flag
    /// that does not apply to the model (`--bulk-modulus` without `penalty`, `--diameter` with
    /// `none`) is an error rather than silently ignored. The result is validated.
    pub fn from_flags(
        liquid: &str,
        bulk_modulus: Option<f64>,
        diameter: Option<f64>,
    ) -> Result<Self, LiquidError> {
        let spec = match liquid {
            "none" => {
                if bulk_modulus.is_some() {
                    return Err(not_applicable("bulk_modulus", "none", "penalty"));
                }
                if diameter.is_some() {
                    return Err(not_applicable(
                        "diameter",
                        "none",
                        "penalty and incompressible",
                    ));
                }
                Self::none()
            }
            "penalty" => Self::penalty(
                bulk_modulus.unwrap_or(THESIS_BULK_MODULUS),
                diameter.unwrap_or(DEFAULT_DIAMETER),
            ),
            "incompressible" => {
                if bulk_modulus.is_some() {
                    return Err(not_applicable("bulk_modulus", "incompressible", "penalty"));
                }
                Self {
                    model: LiquidModel::Incompressible { diameter },
                }
            }
            other => return Err(LiquidError::UnknownModel(other.to_string())),
        };
        spec.validate()?;
        Ok(spec)
    }

    /// Checks the parameters that do not need the network: `bulk_modulus` finite and `> 0`,
    /// `diameter` finite and `≥ 0`. [`build`](Self::build) also checks `f < 1`.
    pub fn validate(&self) -> Result<(), LiquidError> {
        match self.model {
            LiquidModel::None => Ok(()),
            LiquidModel::Penalty {
                bulk_modulus,
                diameter,
            } => {
                check_bulk_modulus(bulk_modulus)?;
                check_diameter(diameter)
            }
            LiquidModel::Incompressible { diameter } => diameter.map_or(Ok(()), check_diameter),
        }
    }

    /// Builds the liquid for a network of total filament length `total_length` (`N L`, units of
    /// `L`) in the reference box `reference`, checking every parameter including
    /// `f = N L D/(lx0 ly0) < 1`.
    pub fn build(&self, total_length: f64, reference: ReferenceBox) -> Result<Liquid, LiquidError> {
        self.validate()?;
        Ok(match self.model {
            LiquidModel::None => Liquid::None,
            LiquidModel::Penalty {
                bulk_modulus,
                diameter,
            } => Liquid::Penalty(PenaltyLiquid::from_network(
                bulk_modulus,
                diameter,
                total_length,
                reference,
            )?),
            LiquidModel::Incompressible { diameter } => {
                Liquid::Incompressible(IncompressibleLiquid {
                    reference,
                    area_fraction: diameter
                        .map(|d| area_fraction(total_length, d, reference))
                        .transpose()?,
                })
            }
        })
    }
}

fn not_applicable(
    flag: &'static str,
    model: &'static str,
    applies_to: &'static str,
) -> LiquidError {
    LiquidError::FlagNotApplicable {
        flag,
        model,
        applies_to,
    }
}

/// Exact incompressibility on a reference box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IncompressibleLiquid {
    reference: ReferenceBox,
    area_fraction: Option<f64>,
}

impl IncompressibleLiquid {
    /// Exact incompressibility on `reference`, with no area fraction to report.
    pub fn new(reference: ReferenceBox) -> Self {
        Self {
            reference,
            area_fraction: None,
        }
    }

    /// The reference box whose area is kept.
    pub fn reference(&self) -> ReferenceBox {
        self.reference
    }

    /// The network area fraction `f0`, if a diameter was given (for reports only).
    pub fn area_fraction(&self) -> Option<f64> {
        self.area_fraction
    }

    /// Which DOF to eliminate for a stage's box boundary conditions
    /// ([`plan_incompressible`]).
    pub fn plan(&self, u1: AxisBc, u2: AxisBc) -> Result<IncompressiblePlan, LiquidError> {
        plan_incompressible(u1, u2, self.reference)
    }
}

/// A built liquid, ready for a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Liquid {
    /// No liquid.
    None,
    /// The penalty liquid: an energy term on `U1`, `U2`.
    Penalty(PenaltyLiquid),
    /// Exact incompressibility: a constraint map, no energy.
    Incompressible(IncompressibleLiquid),
}

impl Liquid {
    /// The liquid's stored energy at `q = [U1, U2, U12]` (the `energy_liquid` column): the
    /// penalty energy, 0 without a liquid or for exact incompressibility (which stores none).
    pub fn energy(&self, q: [f64; 3]) -> f64 {
        match self {
            Liquid::Penalty(p) => p.energy(q),
            _ => 0.0,
        }
    }
}
