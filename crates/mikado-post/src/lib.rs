//! Post-processing of networks and states (thesis ch. 5–6): orientation distributions, slack,
//! principal directions, the affine model, energies and ensemble statistics. It only reads.
//! (Being written: see issue 6.)
#![warn(missing_docs)]
