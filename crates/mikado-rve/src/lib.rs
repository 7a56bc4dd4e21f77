//! DOF maps from a meshed network to equations: the unit cell (thesis §3.1) and the fully
//! periodic RVE with macroscopic DOFs `Q = [U1, U2, U12]` (ch. 4), and the stress from their
//! conjugate forces (eq. 4.10). (Being written: see issue 4.)
#![warn(missing_docs)]
