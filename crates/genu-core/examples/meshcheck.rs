//! Development aid: loads mesh files given on the command line (OBJ/STL, metres or mm) and
//! reports size, closedness, volume and the cost of building the distance structure.
use genu_core::geometry::mesh::{MeshUnit, TriMesh};
use genu_core::geometry::query::MeshSdf;
use std::path::Path;

fn main() {
    let unit = if std::env::args().any(|a| a == "--m") {
        MeshUnit::M
    } else {
        MeshUnit::Mm
    };
    for a in std::env::args().skip(1).filter(|a| !a.starts_with("--")) {
        let t = std::time::Instant::now();
        match TriMesh::load(Path::new(&a), unit) {
            Ok(m) => {
                let load = t.elapsed();
                let closed = m.check_closed(Path::new(&a));
                let (lo, hi) = m.bounding_box().unwrap();
                let t = std::time::Instant::now();
                let sdf = MeshSdf::new(m.clone(), 30.0);
                let build = t.elapsed();
                let c = (lo + hi) / 2.0;
                let q = sdf.query(&c, 1.0, None, true);
                println!("{a}: {} vertices, {} triangles, size {:.1}×{:.1}×{:.1} mm, volume {:.1} cm³, loaded in {load:?}, distance structure in {build:?}; closed: {}; sd at box centre {:?} mm",
                    m.vertices.len(), m.faces.len(), (hi - lo).x * 1e3, (hi - lo).y * 1e3, (hi - lo).z * 1e3, m.signed_volume() * 1e6,
                    closed.map(|_| "yes".to_string()).unwrap_or_else(|e| e.to_string()), q.map(|q| q.sd * 1e3));
            }
            Err(e) => println!("{e}"),
        }
    }
}
