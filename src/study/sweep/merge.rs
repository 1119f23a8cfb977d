//! `basecal merge` of shard tables into the whole sweep's, and
//! `sweep --resume`'s reading back of a partial results file.

use std::path::{Path, PathBuf};

use super::table::cell_text;
use super::{Case, Shard, SweepSpec, SweepTable, TrialRow, empty_table, set_words, vary_words};
use crate::error::{Error, Result};

/// What a refusal of `--resume` tells the user to do.
const RESUME_HINT: &str = "not this sweep's rows: resume with the flags it was written with, \
                           or start again with --force instead of --resume";

/// Reads back, for `sweep --resume`, a results file this sweep wrote in
/// part (`FILE.partial`, its header as [`SweepTable::partial_header`]) or
/// in full (`FILE`, as [`SweepTable::to_csv`]): checks its header against
/// the sweep's columns and every row against the sweep (scene and its
/// `scene_sha256`, mode, trial and case counts, shard, `--set`, `--vary`,
/// seed, varied values), and that no trial is there twice; returns its rows.
/// Errors name the file, the row and what differs, in the file and in this sweep.
pub fn read_resumed(text: &str, path: &Path, spec: &SweepSpec, cases: &[Case]) -> Result<Vec<TrialRow>> {
    if !resumed_header_matches(text, path, spec)? {
        return Ok(Vec::new());
    }
    let read = SweepTable::from_csv(text, path)?;
    for row in &read.rows {
        check_resumed_row(row, path, spec, cases)?;
    }
    if read.rows.iter().any(|r| r.kinematics.is_some()) && read.calibration != spec.calibration {
        return Err(Error::invalid(
            path,
            "calibrate",
            format!("another --calibrate: {RESUME_HINT}"),
        ));
    }
    let mut rows = read.rows;
    rows.sort_by_key(|r| (r.case, r.trial));
    if let Some(pair) = rows
        .windows(2)
        .find(|p| (p[0].case, p[0].trial) == (p[1].case, p[1].trial))
    {
        return Err(Error::invalid(
            path,
            format!("case {} trial {}", pair[1].case, pair[1].trial),
            "twice in the file: it was edited, or written by two sweeps at once",
        ));
    }
    Ok(rows)
}

/// Checks the header of a resumed results file against the sweep's columns
/// (with or without those of the errors between the robots' model bases);
/// false when the file has no rows to read back.
fn resumed_header_matches(text: &str, path: &Path, spec: &SweepSpec) -> Result<bool> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = match reader.records().next() {
        Some(Ok(record)) => record.iter().map(|c| cell_text(c).to_string()).collect(),
        Some(Err(e)) => return Err(Error::invalid(path, "line 1", format!("not CSV: {e}"))),
        None => return Ok(false),
    };
    let table = empty_table(spec);
    let (with, without) = (table.columns_with(true), table.columns_with(false));
    if header != with && header != without {
        let expected = if path.extension().is_some_and(|e| e == "partial") {
            &with
        } else {
            &without
        };
        let i = (0..header.len().max(expected.len()))
            .find(|&i| header.get(i) != expected.get(i))
            .unwrap_or(0);
        let name = |c: Option<&String>| c.map_or_else(|| "(none)".to_string(), |c| format!("'{c}'"));
        return Err(Error::invalid(
            path,
            "header",
            format!(
                "column {} is {} in the file, {} in this sweep (another --method, --calibrate or --vary): {RESUME_HINT}",
                i + 1,
                name(header.get(i)),
                name(expected.get(i))
            ),
        ));
    }
    Ok(text.lines().nth(1).is_some())
}

/// Checks one row of a resumed results file against the sweep: its case
/// count and case, then scene, mode, trials, shard, `--set`, `--vary`,
/// seed, varied values and `scene_sha256`, the first that differs named.
fn check_resumed_row(row: &TrialRow, path: &Path, spec: &SweepSpec, cases: &[Case]) -> Result<()> {
    let shard = spec.shard.unwrap_or(Shard { index: 1, count: 1 });
    let (set, vary) = (set_words(&spec.overrides), vary_words(&spec.varies));
    let quoted = |s: &str| {
        if s.is_empty() {
            "(none)".to_string()
        } else {
            format!("'{s}'")
        }
    };
    let Some(case) = cases.get(row.case).filter(|_| row.cases == cases.len()) else {
        return Err(Error::invalid(
            path,
            format!("case {} trial {}", row.case, row.trial),
            format!(
                "cases {} in the file, {} in this sweep: {RESUME_HINT}",
                row.cases,
                cases.len()
            ),
        ));
    };
    let fields: [(&str, String, String); 9] = [
        ("scene", quoted(&row.scene), quoted(&case.scene.name)),
        ("mode", row.mode.label().to_string(), spec.mode.label().to_string()),
        (
            "trials_per_case",
            row.trials_per_case.to_string(),
            spec.trials.to_string(),
        ),
        (
            "shard",
            format!("--shard {}/{}", row.shard.index, row.shard.count),
            format!("--shard {}/{}", shard.index, shard.count),
        ),
        ("--set", quoted(&row.set), quoted(&set)),
        ("--vary", quoted(&row.vary), quoted(&vary)),
        ("sweep_seed", row.sweep_seed.to_string(), case.scene.seed.to_string()),
        (
            "varied values",
            quoted(&row.values.join(" ")),
            quoted(&case.values.join(" ")),
        ),
        (
            "scene_sha256",
            row.scene_sha256.clone(),
            format!(
                "{} (the scene, after --set and --vary, or a robot file it names has changed)",
                case.scene_sha256
            ),
        ),
    ];
    let differs = |(name, file, this): &(&str, String, String)| {
        if *name == "scene_sha256" {
            row.scene_sha256 != case.scene_sha256
        } else {
            file != this
        }
    };
    if let Some((name, file, this)) = fields.iter().find(|f| differs(f)) {
        return Err(Error::invalid(
            path,
            format!("case {} trial {}", row.case, row.trial),
            format!("{name} {file} in the file, {this} in this sweep: {RESUME_HINT}"),
        ));
    }
    Ok(())
}

/// What every row of one sweep shares, named as a message shows it: the
/// first field in which `row` differs from `first`, as (name, row's, first's).
fn sweep_difference(row: &TrialRow, first: &TrialRow, seed_varied: bool) -> Option<(&'static str, String, String)> {
    let quoted = |s: &str| {
        if s.is_empty() {
            "(none)".to_string()
        } else {
            format!("'{s}'")
        }
    };
    let fields: [(&'static str, String, String); 8] = [
        ("scene", quoted(&row.scene), quoted(&first.scene)),
        ("mode", row.mode.label().to_string(), first.mode.label().to_string()),
        (
            "trials_per_case",
            row.trials_per_case.to_string(),
            first.trials_per_case.to_string(),
        ),
        ("cases", row.cases.to_string(), first.cases.to_string()),
        (
            "shard count",
            format!("--shard K/{}", row.shard.count),
            format!("--shard K/{}", first.shard.count),
        ),
        ("--set", quoted(&row.set), quoted(&first.set)),
        ("--vary", quoted(&row.vary), quoted(&first.vary)),
        (
            "sweep_seed",
            if seed_varied {
                String::new()
            } else {
                row.sweep_seed.to_string()
            },
            if seed_varied {
                String::new()
            } else {
                first.sweep_seed.to_string()
            },
        ),
    ];
    fields.into_iter().find(|(_, a, b)| a != b)
}

/// Merges shard tables (with the files they came from) into the table of the
/// whole sweep: same columns, the same sweep in every row (scene, mode,
/// trial and case counts, shard count, `--set`, `--vary`, seed), no trial
/// twice, every trial present; a missing shard is named. The merged rows
/// are those of the unsharded sweep (shard `1/1`).
pub fn merge(tables: &[(PathBuf, SweepTable)]) -> Result<SweepTable> {
    let Some((first_path, first)) = tables.first() else {
        return Err(Error::invalid("", "merge", "no results files given"));
    };
    let Some(expected) = first.rows.first() else {
        return Err(Error::invalid(first_path, "", "no trials in this file"));
    };
    let seed_varied = first.vary_keys.iter().any(|k| k == "seed");
    let mut rows: Vec<(TrialRow, &Path)> = Vec::new();
    for (path, table) in tables {
        check_shard(path, table, first_path, first, expected, seed_varied)?;
        rows.extend(table.rows.iter().cloned().map(|r| (r, path.as_path())));
    }
    rows.sort_by_key(|(r, _)| (r.case, r.trial));
    check_no_overlap(&rows)?;
    if let Some((path, _)) = tables.iter().find(|(_, t)| t.calibration != first.calibration) {
        return Err(Error::invalid(
            path,
            "calibrate",
            format!(
                "its --calibrate differs from {}'s: not shards of one sweep",
                first_path.display()
            ),
        ));
    }
    // Every trial of the sweep, by its job index (case-major), once.
    if rows.len() != expected.cases * expected.trials_per_case {
        let message = missing_trials(&rows, expected);
        return Err(Error::invalid(first_path, "merge", message));
    }
    let rows = rows
        .into_iter()
        .map(|(mut r, _)| {
            r.shard = Shard { index: 1, count: 1 };
            r
        })
        .collect();
    Ok(SweepTable {
        vary_keys: first.vary_keys.clone(),
        methods: first.methods.clone(),
        calibration: first.calibration,
        rows,
    })
}

/// One shard table checked against the first: its columns, at least one
/// row, and in every row the same sweep (a leftover of another `--shard`
/// count named as such).
fn check_shard(
    path: &Path,
    table: &SweepTable,
    first_path: &Path,
    first: &SweepTable,
    expected: &TrialRow,
    seed_varied: bool,
) -> Result<()> {
    if table.columns() != first.columns() {
        return Err(Error::invalid(
            path,
            "header",
            format!(
                "its columns differ from {}'s: not shards of one sweep",
                crate::names::text_escape(&first_path.display().to_string())
            ),
        ));
    }
    if table.rows.is_empty() {
        return Err(Error::invalid(path, "", "no trials in this file"));
    }
    for row in &table.rows {
        if let Some(("shard count", ..)) = sweep_difference(row, expected, seed_varied) {
            return Err(Error::invalid(
                path,
                format!("case {} trial {}", row.case, row.trial),
                format!(
                    "shard {} of {}, but {} is a shard of {}: a leftover of a sweep with another --shard count; \
                         give merge the {} shards of one sweep",
                    row.shard.index,
                    row.shard.count,
                    first_path.display(),
                    expected.shard.count,
                    expected.shard.count
                ),
            ));
        }
        if let Some((name, this, theirs)) = sweep_difference(row, expected, seed_varied) {
            return Err(Error::invalid(
                path,
                format!("case {} trial {}", row.case, row.trial),
                format!(
                    "{name} {this}, but {} has {name} {theirs}: not shards of one sweep",
                    first_path.display()
                ),
            ));
        }
    }
    Ok(())
}

/// The merged rows (sorted by case and trial) hold no trial twice, and the
/// rows of one case agree in varied values, seed and `scene_sha256`.
fn check_no_overlap(rows: &[(TrialRow, &Path)]) -> Result<()> {
    for pair in rows.windows(2) {
        let ((a, a_path), (b, b_path)) = (&pair[0], &pair[1]);
        if (a.case, a.trial) == (b.case, b.trial) {
            return Err(Error::invalid(
                b_path,
                format!("case {} trial {}", b.case, b.trial),
                format!(
                    "also in {}: a shard was given twice or shards overlap",
                    a_path.display()
                ),
            ));
        }
        if a.case == b.case
            && (a.values != b.values || a.sweep_seed != b.sweep_seed || a.scene_sha256 != b.scene_sha256)
        {
            let (what, this, theirs) = if a.values != b.values {
                ("varied values", b.values.join(" "), a.values.join(" "))
            } else if a.sweep_seed != b.sweep_seed {
                ("sweep_seed", b.sweep_seed.to_string(), a.sweep_seed.to_string())
            } else {
                (
                    "scene_sha256 (the scene after --set and --vary, and its robot files)",
                    b.scene_sha256.clone(),
                    a.scene_sha256.clone(),
                )
            };
            return Err(Error::invalid(
                b_path,
                format!("case {}", b.case),
                format!(
                    "its {what} {this} {} from {}'s {theirs}: not shards of one sweep",
                    if what == "varied values" { "differ" } else { "differs" },
                    a_path.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Why the merged rows are not every trial of the sweep: the shards no file
/// holds, or the shard that lacks some of its trials.
fn missing_trials(rows: &[(TrialRow, &Path)], expected: &TrialRow) -> String {
    let (cases, trials, shards) = (expected.cases, expected.trials_per_case, expected.shard.count);
    let total = cases * trials;
    let mut present = vec![false; total];
    for (row, _) in rows {
        present[row.case * trials + row.trial] = true;
    }
    let shard_file = |k: usize| {
        rows.iter()
            .find(|(r, _)| r.shard.index == k)
            .map(|(_, path)| path.display().to_string())
    };
    let missing: Vec<usize> = (0..total).filter(|j| !present[*j]).collect();
    let mut missing_shards: Vec<usize> = missing.iter().map(|j| j % shards + 1).collect();
    missing_shards.sort_unstable();
    missing_shards.dedup();
    let first_missing = |k: usize| {
        missing
            .iter()
            .find(|j| *j % shards + 1 == k)
            .map_or_else(String::new, |j| format!("case {} trial {}", j / trials, j % trials))
    };
    let absent: Vec<usize> = missing_shards
        .iter()
        .copied()
        .filter(|k| shard_file(*k).is_none())
        .collect();
    if let Some(&k) = absent.first() {
        let list: Vec<String> = absent.iter().map(ToString::to_string).collect();
        format!(
            "{} of {total} trials present: shard{} {} of {shards} missing (no file given holds {}; its first trial: {})",
            rows.len(),
            if absent.len() > 1 { "s" } else { "" },
            list.join(", "),
            if absent.len() > 1 { "their trials" } else { "its trials" },
            first_missing(k)
        )
    } else {
        let k = missing_shards[0];
        format!(
            "{} of {total} trials present: shard {k} of {shards} ({}) lacks {} of its trials (the first: {}): rows were removed",
            rows.len(),
            shard_file(k).unwrap_or_default(),
            missing.iter().filter(|j| *j % shards + 1 == k).count(),
            first_missing(k)
        )
    }
}
