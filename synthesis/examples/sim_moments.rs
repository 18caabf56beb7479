//! Second moments `E{θ²}, E{θ̇²}, E{φ²}, E{φ̇²}; E{u²}` of every controller of the article
//! (Theorem 1 with 4 and 3 states, Algorithm 1, nominal LQR and LQG, R = 1) simulated on the
//! nonlinear MIP at the nominal parameters and the 4 vertices, beside the article's experiment.
//!
//! `cargo run --release --example sim_moments [DURATION_S]` (default 60 s, burn-in 5 s).

use synthesis::simulate::{moments_table, moments_text, SimConfig};
use synthesis::theorem1::LmiOptions;

fn main() {
    let duration = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let cfg = SimConfig {
        duration,
        burn_in: 5.0f64.min(duration / 2.0),
        ..SimConfig::mip_default()
    };
    match moments_table(1.0, &LmiOptions::default(), &cfg, true) {
        Ok(rows) => print!("{}", moments_text(&rows)),
        Err(e) => {
            eprintln!("sim_moments: {e}");
            std::process::exit(1);
        }
    }
}
