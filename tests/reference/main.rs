//! Verification tests, one module per reference solution. Each module's header cites its
//! reference and states where its tolerances come from.

mod cantilever_small_load;
mod circle_end_moment;
mod column;
mod elastica;
mod elastica_cantilever;
mod euler_buckling_clamped;
mod euler_buckling_pinned;
mod snap_through_arch;
mod thesis_incremental_scheme;
