//! `linematch spc`: statistical process control over the results database:
//! per feature n, mean, sigma, Cp/Cpk (and Pp/Ppk) against the limits stored
//! with each row, yield, and an I-MR control chart PNG. Thin over the results
//! crate.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use results::store::Filter;
use scan::io::AtomicDir;

#[derive(Args, Debug)]
pub struct SpcArgs {
    /// Results database: a SQLite file (PATH or sqlite:PATH) or postgres://… (as
    /// `linematch inspect --db`).
    #[arg(long, value_name = "URL")]
    pub db: String,
    /// Only this feature (max_mm, min_mm, mean_mm, p95_abs_mm,
    /// in_tolerance_share, robust_sigma_mm, alignment_rms_mm, overlap,
    /// coverage, defects, region.NAME.max_abs_mm, region.NAME.coverage);
    /// repeatable; default: every feature recorded.
    #[arg(long, value_name = "NAME")]
    pub feature: Vec<String>,
    /// Parts inspected at or after T (RFC 3339 such as 2025-03-01T06:00:00Z,
    /// a date 2025-03-01 = its midnight UTC, or unix seconds).
    #[arg(long, value_name = "T")]
    pub since: Option<String>,
    /// Parts inspected before T (same forms as --since).
    #[arg(long, value_name = "T")]
    pub until: Option<String>,
    /// Only the parts of this run (`linematch inspect --run`).
    #[arg(long, value_name = "ID")]
    pub run: Option<String>,
    /// Output folder: spc.json, spc.csv, chart_<feature>.png (written atomically).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
}

fn bad(what: &str, reason: String) -> anyhow::Error {
    scan::Error::Invalid {
        what: what.into(),
        reason,
    }
    .into()
}

/// Unix seconds of an RFC 3339 time, a date (midnight UTC) or a number.
pub fn parse_time(flag: &str, s: &str) -> anyhow::Result<f64> {
    if let Ok(v) = s.parse::<f64>() {
        if v.is_finite() {
            return Ok(v);
        }
    }
    if let Ok(t) = chrono::DateTime::parse_from_rfc3339(s) {
        return Ok(t.timestamp_millis() as f64 * 1e-3);
    }
    if let Ok(d) = chrono::NaiveDate::parse_from_str(s, "%Y-%m-%d") {
        if let Some(t) = d.and_hms_opt(0, 0, 0) {
            return Ok(t.and_utc().timestamp() as f64);
        }
    }
    Err(bad(
        flag,
        format!("`{s}` is not an RFC 3339 time (2025-03-01T06:00:00Z), a date (2025-03-01) or unix seconds"),
    ))
}

/// "  2 beyond the control limits; run rules 2 (at 5), 4 (at 11)": what the
/// operator should look at, empty when the chart is in control.
fn run_rules_note(f: &results::spc::FeatureStats) -> String {
    let mut parts = Vec::new();
    if !f.out_of_control.is_empty() {
        parts.push(format!(
            "{} beyond the control limits",
            f.out_of_control.len()
        ));
    }
    let others: Vec<String> = f
        .run_rule_signals
        .iter()
        .filter(|s| s.rule != 1)
        .map(|s| format!("{} (at {})", s.rule, s.index))
        .collect();
    if !others.is_empty() {
        parts.push(format!("run rules {}", others.join(", ")));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!("  {}", parts.join("; "))
    }
}

pub fn run(a: SpcArgs) -> anyhow::Result<()> {
    let since = a
        .since
        .as_deref()
        .map(|s| parse_time("--since", s))
        .transpose()?;
    let until = a
        .until
        .as_deref()
        .map(|s| parse_time("--until", s))
        .transpose()?;
    if let (Some(s), Some(u)) = (since, until) {
        if u <= s {
            return Err(bad("--until", "is not after --since".into()));
        }
    }
    let out = AtomicDir::new(&a.out, a.force)?;
    let mut store = results::Store::open(&a.db)?;
    let base = Filter {
        feature: None,
        since_unix_s: since,
        until_unix_s: until,
        run_id: a.run.clone(),
    };
    let mut rows = Vec::new();
    if a.feature.is_empty() {
        rows = store.feature_rows(&base)?;
    } else {
        for f in &a.feature {
            let r = store.feature_rows(&Filter {
                feature: Some(f.clone()),
                ..base.clone()
            })?;
            if r.is_empty() {
                eprintln!("warning: no rows of feature `{f}` in this selection");
            }
            rows.extend(r);
        }
    }
    if rows.is_empty() {
        return Err(bad(
            "selection",
            format!(
                "{} holds no inspected part in this selection (run {:?}, since {:?}, until {:?})",
                store.location().display(),
                a.run,
                a.since,
                a.until
            ),
        ));
    }
    let stats = results::spc::all_stats(&rows);
    let subtitle = format!(
        "{}; run {}; {} to {}",
        store.location().display(),
        a.run.as_deref().unwrap_or("(all)"),
        a.since.as_deref().unwrap_or("(first)"),
        a.until.as_deref().unwrap_or("(last)")
    );
    results::chart::write_spc_outputs(out.path(), &stats, &subtitle)?;
    let dir = out.commit().context("writing the SPC folder")?;
    let cap = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
    println!(
        "{:<28} {:>5} {:>11} {:>11} {:>7} {:>7} {:>7}",
        "feature", "n", "mean", "sigma", "Cp", "Cpk", "yield"
    );
    for f in &stats {
        println!(
            "{:<28} {:>5} {:>11.5} {:>11.5} {:>7} {:>7} {:>6.1}%{}",
            f.name,
            f.n,
            f.mean,
            f.sigma,
            cap(f.cp),
            cap(f.cpk),
            100.0 * f.yield_share,
            run_rules_note(f)
        );
    }
    println!(
        "wrote {} (spc.json, spc.csv, {} chart(s))",
        dir.display(),
        stats.len()
    );
    Ok(())
}
