//! Writes one Theorem 1 instance of the scaling family ([`benchmarks::theorem1_instance`])
//! as an SDPA file, to time it with `lmi solve` or the peers' scripts:
//!
//! ```text
//! cargo run --release -p benchmarks --example export_thm1 -- STATES VERTICES OUT.dat-s
//! ```
use benchmarks::theorem1_instance;
use std::process::ExitCode;
use synthesis::theorem1::{LmiOptions, Theorem1};

fn run(args: &[String]) -> Result<(), String> {
    let [_, n, vertices, out] = args else {
        return Err("usage: export_thm1 STATES VERTICES OUT.dat-s".into());
    };
    let n: usize = n.parse().map_err(|e| format!("STATES {n:?}: {e}"))?;
    let vertices: usize = vertices
        .parse()
        .map_err(|e| format!("VERTICES {vertices:?}: {e}"))?;
    let inst = theorem1_instance(n, vertices).map_err(|e| e.to_string())?;
    let mut t = Theorem1::new(
        &inst.vertices,
        inst.q.as_ref(),
        inst.r.as_ref(),
        &LmiOptions::default(),
    )
    .map_err(|e| e.to_string())?;
    let p = t.model_mut().problem().map_err(|e| e.to_string())?;
    std::fs::write(out, sdp_core::sdpa::write_string(&p)).map_err(|e| format!("{out}: {e}"))?;
    eprintln!("{}: m = {}, written to {out}", inst.name, p.num_vars());
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("export_thm1: {msg}");
            ExitCode::FAILURE
        }
    }
}
