//! The `mikado` command.
#![warn(missing_docs)]

fn main() {
    println!("mikado");
}
