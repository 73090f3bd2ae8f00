//! Every file in tests/manifests/bad/ is a manifest that must be refused with the exact message
//! written in its `.expected` file beside it (the message after "<file>: ").

use std::path::Path;

#[test]
fn bad_manifests_give_their_exact_messages() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/manifests/bad");
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    entries.sort();
    assert!(entries.len() >= 10, "expected a folder of bad manifests");
    let mut failures = Vec::new();
    for path in entries {
        let expected_file = path.with_extension("expected");
        let expected = std::fs::read_to_string(&expected_file)
            .unwrap_or_else(|_| panic!("{} has no .expected file", path.display()));
        let expected = format!("{}: {}", path.display(), expected.trim_end());
        match poretrap::manifest::from_path(&path) {
            Ok(_) => failures.push(format!("{}: accepted, expected an error", path.display())),
            Err(e) => {
                let got = e.to_string();
                if got != expected {
                    failures.push(format!("expected: {expected}\n     got: {got}"));
                }
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}
