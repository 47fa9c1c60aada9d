//! One integration test binary, one module per stage (see tests/README.md).

mod cli;
mod compress;
mod face;
mod flat;
mod gltf;
mod gltf_writer;
mod golden;
mod limits;
mod memory;
mod obj;
mod outputs;
mod papercraft;
mod portrait;
mod preview;
mod print;
mod print_3mf;
mod print_detail;
mod relief;
mod sequence;
mod util;
mod viewer;
mod weights;

/// The path of a file in `tests/data`, as a string for command lines.
pub fn obj_path(name: &str) -> String {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("data")
        .join(name)
        .display()
        .to_string()
}
