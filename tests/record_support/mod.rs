//! Shared by the recording tests: the reference Python reader (`tests/mcap_read.py`).

use std::path::Path;
use std::process::Command;

fn python_has_mcap() -> bool {
    Command::new("python3")
        .args(["-c", "import mcap, google.protobuf"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// The reference Python reader (`tests/mcap_read.py`: both of its readers, every message
/// decoded and checked against its schema) reads `file`; skipped without `mcap` unless
/// `CDPR_REQUIRE_PYTHON` is set (CI). Returns its output.
pub fn python_reads(file: &Path) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mcap_read.py");
    if python_has_mcap() {
        let o = Command::new("python3").arg(&script).arg(file).output().unwrap();
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(
            o.status.success(),
            "mcap_read.py {}:\n{out}\n{}",
            file.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        eprintln!("{out}");
        out
    } else if std::env::var_os("CDPR_REQUIRE_PYTHON").is_some() {
        panic!("CDPR_REQUIRE_PYTHON is set but `python3 -c 'import mcap, google.protobuf'` fails");
    } else {
        eprintln!("skipping tests/mcap_read.py: python3 cannot import mcap and protobuf (pip install mcap protobuf)");
        String::new()
    }
}
