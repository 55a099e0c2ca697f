//! The new ridges of a buckling run written before `new_ridges` was in the summary (ridgesim
//! < 0.3): reads DIR/threshold.vtu, DIR/buckled.vtu and DIR/profile_rest.csv of a
//! `ridgesim buckle --out DIR` and prints what the summary's `new_ridges` key would hold
//! (docs/model.md §7), as JSON.
//!
//! ```text
//! cargo run --release --example new_ridges -- DIR
//! ```

fn main() -> Result<(), ridgesim::Error> {
    let dir = std::env::args().nth(1).expect("usage: new_ridges DIR (a `ridgesim buckle --out DIR`)");
    let found = ridgesim::experiment::buckle::new_ridges_of_run(std::path::Path::new(&dir))?;
    println!("{}", serde_json::to_string_pretty(&found).unwrap());
    Ok(())
}
