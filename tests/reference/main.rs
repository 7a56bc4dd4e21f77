//! Verification tests, one module per reference solution. Each module's header cites its
//! reference and states where its tolerances come from.
