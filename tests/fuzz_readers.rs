//! A short bounded pass of the mutation fuzzer (`examples/fuzz.rs`) over every target: no
//! panic and no hang in a few thousand inputs. The long runs and their figures are in the
//! fuzzer's own output (`cargo run --release --example fuzz -- <target> --seconds 600`).

#[path = "../examples/fuzz.rs"]
#[allow(dead_code)]
mod fuzz;

use std::path::Path;
use std::time::Duration;

#[test]
fn a_short_fuzz_pass_finds_no_panic_and_no_hang() {
    fuzz::quiet_panics();
    let save = tempfile::tempdir().unwrap();
    let mut lines = Vec::new();
    let mut findings = Vec::new();
    for target in fuzz::TARGETS {
        let cfg = fuzz::Config {
            target: target.to_string(),
            duration: Duration::MAX,
            iterations: match target {
                "manifest" => 300,
                "checkpoint" => 100,
                _ => 500,
            },
            seed: 18,
            corpus: Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus"),
            save: save.path().to_path_buf(),
            timeout: Duration::from_secs(10),
        };
        let r = fuzz::run(&cfg).unwrap();
        lines.push(format!(
            "{target}: {} executions, {} crashes, {} hangs, {} outcomes in {:.1} s",
            r.executions,
            r.crashes,
            r.hangs,
            r.outcomes,
            r.elapsed.as_secs_f64()
        ));
        assert_eq!(r.executions, cfg.iterations, "{target}");
        assert!(
            r.outcomes > 1,
            "{target}: every input gave the same outcome"
        );
        findings.extend(r.findings);
    }
    eprintln!("{}", lines.join("\n"));
    assert!(findings.is_empty(), "\n{}", findings.join("\n"));
}
