//! Prints the statistics of a small generated network (a smoke example).
use mikado_network::{BoundaryModel, FilamentCount, GeneratorOptions, MeshOptions, Network};

fn main() {
    let mut net = Network::generate(&GeneratorOptions::new(
        [4.0, 4.0],
        FilamentCount::Density(13.0),
        1,
    ))
    .expect("valid options");
    println!("{}", serde_json::to_string(&net.stats()).expect("json"));
    let r = net.prune(BoundaryModel::Periodic).unwrap().clone();
    println!("{}", serde_json::to_string(&r).expect("json"));
    let mesh = net.mesh(&MeshOptions::default()).expect("mesh");
    println!(
        "nodes {} elements {}",
        mesh.nodes.len(),
        mesh.elements.len()
    );
}
