//! The liquid cell (thesis ch. 5): a bulk-modulus volume term on the macroscopic DOFs, and exact
//! incompressibility. (Being written: see issue 5.)
#![warn(missing_docs)]
