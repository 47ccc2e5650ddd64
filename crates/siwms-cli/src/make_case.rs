//! `siwms-cli make-case CONFIG --out DIR`: writes a synthetic measurement case.

use std::path::Path;

use anyhow::{Context, Result};
use siwms_core::diagnose::truth::{generate, GenConfig};

/// Generates the case of the generator config `config` into `out`.
pub fn make_case(config: &Path, out: &Path) -> Result<()> {
    let text = std::fs::read_to_string(config)
        .with_context(|| format!("cannot read {}", config.display()))?;
    let gen = GenConfig::from_toml_str(&text)?;
    let t0 = std::time::Instant::now();
    let case = generate(&gen)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    for (name, body) in &case.files {
        std::fs::write(out.join(name), body)
            .with_context(|| format!("cannot write {}", out.join(name).display()))?;
    }
    let mut truth =
        String::from("# The reality's parameters (not part of the case; for checking)\n");
    for (k, v) in &case.truth {
        truth.push_str(&format!("{k} = {v}\n"));
    }
    truth.push_str(&format!(
        "# effects: {}\nstrength = {}\n",
        gen.effects.ids().join(", "),
        case.strength
    ));
    for (k, v) in &case.strength_by_channel {
        truth.push_str(&format!("strength.{k} = {v}\n"));
    }
    std::fs::write(out.join("truth.txt"), truth)?;
    eprintln!(
        "make-case: {} files in {} ({:.1} s)",
        case.files.len(),
        out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
