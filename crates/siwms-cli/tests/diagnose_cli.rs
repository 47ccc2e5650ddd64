//! `siwms-cli diagnose`: bad replay flags are refused before anything is read or written.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_siwms-cli"))
}

/// `--step` and `--window` outside their ranges: the run fails, the message names the flag,
/// the field, its range and the default, and no output folder appears.
#[test]
fn bad_replay_flags_name_the_flag_and_write_nothing() {
    let out = std::env::temp_dir().join(format!("siwms-diag-flags-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    for (flag, value, field) in [
        ("--step", "0.01", "replay.dt"),
        ("--step", "-1e-4", "replay.dt"),
        ("--step", "NaN", "replay.dt"),
        ("--window", "0", "replay.window_s"),
    ] {
        let st = bin()
            .args(["diagnose", "no-such-case", "--out"])
            .arg(&out)
            .arg(format!("{flag}={value}"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&st.stderr);
        assert!(!st.status.success(), "{flag} {value} accepted");
        assert!(
            err.contains(&format!("{flag}: ")) && err.contains(field) && err.contains("default"),
            "{flag} {value}: {err}"
        );
        assert!(!out.exists(), "{flag} {value}: output written");
    }
}
