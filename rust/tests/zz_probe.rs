use _core::{ModelSpec};
use std::time::Instant;
#[test]
fn probe() {
    let json = std::fs::read_to_string(format!("{}/benches/fixtures/seed_80.json", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let spec = ModelSpec::from_json(&json).unwrap();
    let layout = _core::layout::Layout::build(&spec).unwrap();
    for _ in 0..3 {
        let t2 = Instant::now();
        let infra = _core::assembly::assemble(&spec, &layout).unwrap();
        let t3 = Instant::now();
        println!("assemble {:?} {:?}", t3 - t2, infra.deck_omegas);
    }
}
