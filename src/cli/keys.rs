//! `covtune keys`: every preset key as a Markdown table.

use std::io::Write as _;

use anyhow::Result;

use covtune_core::preset::{SCHEMA, Value};

/// Prints the table: key, type and range, default, unit, live or restart, origin, when it acts
/// at all, meaning.
pub fn run() -> Result<()> {
    let mut out = String::from(
        "| key | type / range | default | unit | applies | origin | acts when | meaning |\n|---|---|---|---|---|---|---|---|\n",
    );
    for p in SCHEMA {
        let default = match p.default_value() {
            Value::Text(v) => format!("`{v}`"),
            other => other.to_string(),
        };
        out.push_str(&format!(
            "| `{}` | {} | {default} | {} | {} | {} | {} | {} |\n",
            p.name(),
            p.kind.describe(),
            p.unit,
            p.apply.label(),
            p.origin.label(),
            p.acts.when,
            p.doc
        ));
    }
    std::io::stdout().write_all(out.as_bytes())?;
    Ok(())
}
