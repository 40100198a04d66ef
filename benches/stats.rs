//! The comparison as a benchmark: `penumbra stats` on the shipped sample scenes, printing
//! each method's best total shadow time and its ratio to the buffer's.
//!
//! `cargo bench --bench stats` runs both scenes at 320x240 with the default sweep;
//! `PENUMBRA_BENCH_FULL=1` uses the scenes' own 640x480. Exits non-zero if any method's
//! irradiance disagrees with the buffer's.

use std::path::Path;

use penumbra::scene::{self, overrides::Overrides};
use penumbra::shadows::Accel;
use penumbra::stats::{self, Resolution, StatsOptions};

fn main() {
    let full = std::env::var_os("PENUMBRA_BENCH_FULL").is_some();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut ok = true;
    for name in ["sample-a.toml", "sample-b.toml"] {
        let mut sc = scene::load(&root.join("scenes").join(name)).expect("shipped scene loads");
        if !full {
            Overrides {
                width: Some(320),
                height: Some(240),
                ..Default::default()
            }
            .apply(&mut sc)
            .expect("valid size");
        }
        let rob = Resolution::Rob {
            sectors: sc.render.sectors,
            bands: sc.render.bands,
        };
        let opts = StatsOptions {
            runs: stats::plan(None, None, rob),
            repeat: 3,
            cull: false,
        };
        let report = stats::run(&sc, &opts).expect("stats run");
        println!("== {name}");
        print!("{}", report.table());
        let best_rob = report.rows[report.reference].shadow_s;
        for a in [Accel::LightBuffer, Accel::Grid, Accel::Combined] {
            if let Some(b) = report.best(a) {
                println!(
                    "{name}: {} at {} / rob = {:.2}",
                    a.name(),
                    b.res.label(),
                    b.shadow_s / best_rob
                );
            }
        }
        ok &= report.all_agree();
    }
    if !ok {
        eprintln!("some method's irradiance disagrees with the buffer's");
        std::process::exit(1);
    }
}
