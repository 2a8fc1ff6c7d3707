//! Development aid: compares the TKA model's assembled Jacobian with central differences.
use genu_core::mech::Loads;
use genu_core::model::Model;
use nalgebra::DVector;
use std::path::Path;

fn main() {
    let model = Model::load(Path::new("assets/models/tka_balancing.toml")).unwrap();
    let sys = &model.system;
    let n = sys.ndof;
    let nout = *sys.output_offsets.last().unwrap();
    let mut out = vec![0.0; nout];
    for trial in 0..6 {
        let mut dx = DVector::zeros(n);
        for i in 0..n {
            dx[i] = ((trial * 7 + i * 13) as f64).sin() * if i < 3 { 2e-5 } else { 2e-5 };
        }
        dx[1] += 6e-5; // into contact
        let states = sys.moved(&model.assembly, &dx);
        let mut loads = Loads::new(n, true);
        sys.evaluate(&states, &mut loads, &mut out);
        let k = loads.k.clone();
        let mut plain = Loads::new(n, false);
        let mut worst = 0.0f64;
        for j in 0..n {
            let mut e = DVector::zeros(n);
            let h = if j < 3 { 1e-9 } else { 1e-8 };
            e[j] = h;
            sys.evaluate(&sys.moved(&states, &e), &mut plain, &mut out);
            let qp = plain.q.clone();
            sys.evaluate(&sys.moved(&states, &(-&e)), &mut plain, &mut out);
            let num = (qp - &plain.q) / (2.0 * h);
            let err = (&num - k.column(j)).abs().max() / k.column(j).abs().max().max(1.0);
            worst = worst.max(err);
            if err > 1e-3 {
                println!(
                    "trial {trial} col {j}: rel err {err:.2e}\n num {:?}\n ana {:?}",
                    num.as_slice(),
                    k.column(j).as_slice()
                );
            }
        }
        println!(
            "trial {trial}: worst rel {worst:.2e}; medial {:.1} N lateral {:.1} N",
            out[sys.output_offsets[sys.force_index("medial").unwrap()]],
            out[sys.output_offsets[sys.force_index("lateral").unwrap()]]
        );
    }
}
