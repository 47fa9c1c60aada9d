//! One integration test binary, one module per stage (see tests/README.md).

mod cli;
mod obj;
mod relief;
mod util;
mod weights;
