//! `gearopt study`: batch design trade studies, resumable, sharded over a Slurm job array, and
//! `gearopt study merge`.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use gearopt::io::{read_lines, write_atomic, LineLog, OutputSet};
use gearopt::report::study as report;
use gearopt::study::outcome::{completeness, unique};
use gearopt::study::run::{run_cases, CaseRecord, RunCounts};
use gearopt::study::{Shard, Study};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Exit code of a study with failed cases, or of a merge with missing cases.
pub const EXIT_INCOMPLETE: i32 = 4;

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct StudyArgs {
    #[command(subcommand)]
    pub merge: Option<StudyCommand>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(Subcommand, Debug)]
pub enum StudyCommand {
    /// Merge the outputs of shards (shard folders, or the folder a job array wrote into) into
    /// one table, summary, report and pictures; report missing and duplicated cases (exit code
    /// 4 when cases are missing).
    Merge(MergeArgs),
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Study file (TOML): [study] base, analyses, set; [grid] value lists; [[cases]];
    /// [safe_range], [optimise], [report] options (see the README).
    pub study: Option<PathBuf>,
    /// Output folder [default: out/<study file stem>/]; a shard writes into DIR/shard-K-of-N/.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Run only shard K of N (K = 1..N): every N-th case from the K-th. Inside a Slurm array
    /// task the shard comes from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT.
    #[arg(long, value_name = "K/N", allow_hyphen_values = true)]
    pub shard: Option<String>,
    /// Write a ready sbatch array script of N tasks into DIR (absolute paths) and print how to
    /// submit and merge, instead of running.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub slurm: Option<usize>,
    /// Run although DIR holds results of a different version of the study (records of cases
    /// that are no longer in the study are dropped).
    #[arg(long)]
    pub force: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Shard folders, or folders holding shard-K-of-N/ folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output folder of the merged results.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Merge although the study file changed since the shards ran.
    #[arg(long)]
    pub force: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `study.json`: what ran into a folder.
#[derive(Serialize, Deserialize)]
struct Manifest {
    study: PathBuf,
    name: String,
    fingerprint: String,
    settings_hash: String,
    shard: Option<Shard>,
    /// The ids of the cases of this folder (all, or the shard's).
    cases: Vec<String>,
}

pub fn run_study(a: &StudyArgs) -> Result<i32> {
    if let Some(StudyCommand::Merge(m)) = &a.merge {
        return run_merge(m);
    }
    let r = &a.run;
    let Some(file) = &r.study else {
        // A usage error (exit code 2), like clap's own.
        eprintln!(
            "error: a study file is required: gearopt study STUDY.toml (or gearopt study merge \
             DIR… --out DIR); see gearopt study --help"
        );
        return Ok(2);
    };
    let study = Study::load(file)?;
    let dir = r
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(file.file_stem().unwrap_or_default()));
    gearopt::io::writable_dir(&dir)
        .with_context(|| format!("--out {}: cannot write the outputs there", dir.display()))?;
    if let Some(n) = r.slurm {
        return write_sbatch(&study, &dir, n, r.quiet);
    }
    let shard = match &r.shard {
        Some(s) => Some(
            Shard::parse(s)
                .with_context(|| format!("--shard {s}: expected K/N with 1 <= K <= N, e.g. 2/4"))?,
        ),
        None => {
            let env = |k: &str| std::env::var(k).ok();
            Shard::from_slurm(
                env("SLURM_ARRAY_TASK_ID").as_deref(),
                env("SLURM_ARRAY_TASK_MIN").as_deref(),
                env("SLURM_ARRAY_TASK_COUNT").as_deref(),
            )
        }
    };
    let out = match shard {
        Some(s) => dir.join(s.folder()),
        None => dir.clone(),
    };
    run_into(&study, shard, &out, r.force, r.quiet)
}

/// Run the study's (shard's) cases that `out` has no record of yet.
fn run_into(
    study: &Study,
    shard: Option<Shard>,
    out: &Path,
    force: bool,
    quiet: bool,
) -> Result<i32> {
    let cases = match shard {
        Some(s) => study.shard(s.k, s.n),
        None => study.cases.iter().collect(),
    };
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let manifest_path = out.join("study.json");
    if let Some(old) = read_manifest(&manifest_path)? {
        if old.fingerprint != study.fingerprint && !force {
            bail!(
                "{} holds results of a different version of the study ({}); rerun with --force \
                 to keep the records of the cases that are still in it, or use another --out",
                out.display(),
                old.study.display()
            );
        }
    }
    let ids: std::collections::BTreeSet<&str> = cases.iter().map(|c| c.id.as_str()).collect();
    // The records already there (whole lines only), of cases of this study and shard.
    let log_path = out.join("results.jsonl");
    let mut kept: Vec<CaseRecord> = read_lines(&log_path)?
        .iter()
        .filter_map(|l| serde_json::from_str::<CaseRecord>(l).ok())
        .filter(|r| ids.contains(r.id.as_str()))
        .collect();
    kept = unique(kept);
    let done: std::collections::BTreeSet<String> = kept.iter().map(|r| r.id.clone()).collect();
    let todo: Vec<_> = cases
        .into_iter()
        .filter(|c| !done.contains(&c.id))
        .collect();
    let manifest = Manifest {
        study: study.file.clone(),
        name: study.name.clone(),
        fingerprint: study.fingerprint.clone(),
        settings_hash: study.settings_hash.clone(),
        shard,
        cases: ids.iter().map(|s| s.to_string()).collect(),
    };
    write_atomic(
        &manifest_path,
        gearopt::report::to_json("study.json", &manifest)?.as_bytes(),
    )?;
    let mut jsonl = String::new();
    for r in &kept {
        jsonl.push_str(&report::json_line(r)?);
        jsonl.push('\n');
    }
    let log = LineLog::create(&log_path, &jsonl)?;
    let csv = LineLog::create(&out.join("results.csv"), &report::results_csv(study, &kept))?;
    let bar = progress(quiet, todo.len() as u64, &study.name);
    if !quiet && !kept.is_empty() {
        eprintln!(
            "{} cases recorded already, {} to run",
            kept.len(),
            todo.len()
        );
    }
    let t = Instant::now();
    let errors = std::sync::Mutex::new(Vec::new());
    let sink = |rec: CaseRecord, n: RunCounts| {
        let written = report::json_line(&rec)
            .map_err(anyhow::Error::from)
            .and_then(|l| log.append(&l).map_err(anyhow::Error::from))
            .and_then(|_| {
                csv.append(&report::csv_line(study, &rec))
                    .map_err(anyhow::Error::from)
            });
        if let Err(e) = written {
            if let Ok(mut v) = errors.lock() {
                v.push(e.to_string());
            }
        }
        bar.set_message(format!("{} done, {} failed", n.done, n.failed));
        bar.inc(1);
    };
    run_cases(study, &todo, &sink);
    bar.finish_and_clear();
    if let Some(e) = errors.into_inner().unwrap_or_default().first() {
        bail!("cannot record a case: {e}");
    }
    let records = unique(
        read_lines(&log_path)?
            .iter()
            .filter_map(|l| serde_json::from_str::<CaseRecord>(l).ok())
            .collect(),
    );
    finish(
        study,
        shard,
        &records,
        out,
        t.elapsed().as_secs_f64() * 1e3,
        quiet,
    )
}

/// The final table (in case order), summary, pictures and report of a folder's records.
fn finish(
    study: &Study,
    shard: Option<Shard>,
    records: &[CaseRecord],
    out: &Path,
    elapsed_ms: f64,
    quiet: bool,
) -> Result<i32> {
    let expected: Vec<&gearopt::study::Case> = match shard {
        Some(s) => study.shard(s.k, s.n),
        None => study.cases.iter().collect(),
    };
    let sub = Study {
        cases: expected.into_iter().cloned().collect(),
        ..study.clone()
    };
    let c = completeness(&sub, records);
    // The summary files are one set (study.manifest.json written last); results.jsonl and
    // study.json are the resumable record of the cases.
    let mut set = OutputSet::begin(out, "study")?;
    set.write(
        "results.csv",
        report::results_csv(study, records).as_bytes(),
    )?;
    set.write(
        "summary.json",
        report::summary_json(study, records, &c, elapsed_ms)?.as_bytes(),
    )?;
    let pics = report::pictures(study, records)?;
    let mut names = Vec::new();
    for (file, png, caption) in pics {
        set.write(&file, &png)?;
        names.push((file, caption));
    }
    set.write(
        "report.md",
        report::report_md(study, records, &c, &names, elapsed_ms).as_bytes(),
    )?;
    set.finish()?;
    if !quiet {
        sayln!(
            "gearopt study {}: {} of {} cases recorded ({} failed, {} missing) in {:.1} s; wrote {}/{{results.csv, results.jsonl, summary.json, report.md{}}}",
            study.name,
            c.recorded,
            c.expected,
            c.failed,
            c.missing.len(),
            elapsed_ms / 1e3,
            out.display(),
            names.iter().map(|(f, _)| format!(", {f}")).collect::<String>()
        );
        for r in records.iter().filter(|r| r.error.is_some()) {
            eprintln!(
                "case {} failed: {}",
                r.index,
                r.error.as_deref().unwrap_or("")
            );
        }
    }
    Ok(if c.failed > 0 || !c.missing.is_empty() {
        EXIT_INCOMPLETE
    } else {
        0
    })
}

fn read_manifest(path: &Path) -> Result<Option<Manifest>> {
    match std::fs::read_to_string(path) {
        Ok(s) => {
            Ok(Some(serde_json::from_str(&s).with_context(|| {
                format!("cannot read {}", path.display())
            })?))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("cannot read {}", path.display())),
    }
}

fn progress(quiet: bool, len: u64, name: &str) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(len)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "study {prefix} [{bar:40}] {pos}/{len} cases, {msg}, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_prefix(name.to_string());
    bar.set_message("0 done, 0 failed");
    bar
}

/// The shard folders of a merge argument: the folder itself if it holds results, else its
/// shard-K-of-N/ folders.
fn shard_dirs(d: &Path) -> Result<Vec<PathBuf>> {
    if d.join("study.json").exists() {
        return Ok(vec![d.to_path_buf()]);
    }
    let mut v: Vec<PathBuf> = std::fs::read_dir(d)
        .with_context(|| format!("cannot read {}", d.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_dir()
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("shard-"))
                && p.join("study.json").exists()
        })
        .collect();
    v.sort();
    if v.is_empty() {
        bail!(
            "{}: neither study results nor shard-K-of-N folders",
            d.display()
        );
    }
    Ok(v)
}

fn run_merge(m: &MergeArgs) -> Result<i32> {
    let t = Instant::now();
    gearopt::io::writable_dir(&m.out)
        .with_context(|| format!("--out {}: cannot write the outputs there", m.out.display()))?;
    let mut dirs = Vec::new();
    for d in &m.dirs {
        dirs.extend(shard_dirs(d)?);
    }
    let mut manifests = Vec::new();
    for d in &dirs {
        manifests.push(read_manifest(&d.join("study.json"))?.context("no study.json")?);
    }
    let first = &manifests[0];
    if let Some(other) = manifests
        .iter()
        .find(|x| x.fingerprint != first.fingerprint)
    {
        bail!(
            "the folders hold different studies ({} and {})",
            first.study.display(),
            other.study.display()
        );
    }
    let study = Study::load(&first.study)?;
    if study.fingerprint != first.fingerprint && !m.force {
        bail!(
            "{} changed since the shards ran; merge with --force to use the current cases",
            first.study.display()
        );
    }
    let mut records = Vec::new();
    for d in &dirs {
        records.extend(
            read_lines(&d.join("results.jsonl"))?
                .iter()
                .filter_map(|l| serde_json::from_str::<CaseRecord>(l).ok()),
        );
    }
    let c = completeness(&study, &records);
    let records = unique(records);
    std::fs::create_dir_all(&m.out)
        .with_context(|| format!("cannot create {}", m.out.display()))?;
    let mut jsonl = String::new();
    for r in &records {
        jsonl.push_str(&report::json_line(r)?);
        jsonl.push('\n');
    }
    write_atomic(&m.out.join("results.jsonl"), jsonl.as_bytes())?;
    let manifest = Manifest {
        study: first.study.clone(),
        name: first.name.clone(),
        fingerprint: first.fingerprint.clone(),
        settings_hash: first.settings_hash.clone(),
        shard: None,
        cases: study.cases.iter().map(|c| c.id.clone()).collect(),
    };
    write_atomic(
        &m.out.join("study.json"),
        gearopt::report::to_json("study.json", &manifest)?.as_bytes(),
    )?;
    if !m.quiet {
        sayln!(
            "merged {} folder(s): {} records of {} cases; missing: {}; duplicated: {}",
            dirs.len(),
            c.recorded,
            c.expected,
            if c.missing.is_empty() {
                "none".to_string()
            } else {
                format!("{:?}", c.missing)
            },
            if c.duplicated.is_empty() {
                "none".to_string()
            } else {
                c.duplicated
                    .iter()
                    .map(|(id, n)| format!("{id} ×{n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
    finish(
        &study,
        None,
        &records,
        &m.out,
        t.elapsed().as_secs_f64() * 1e3,
        m.quiet,
    )
}

/// `DIR/study.sbatch`: an array of `n` tasks, each running its shard into DIR.
fn write_sbatch(study: &Study, dir: &Path, n: usize, quiet: bool) -> Result<i32> {
    if n == 0 || n > study.cases.len().max(1) {
        bail!(
            "--slurm {n}: between 1 and the number of cases ({})",
            study.cases.len()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let dir = std::fs::canonicalize(dir)?;
    let bin = std::env::current_exe().context("cannot locate the gearopt binary")?;
    let quote = |p: &Path| format!("'{}'", p.display().to_string().replace('\'', "'\\''"));
    let script = format!(
        "#!/bin/bash\n\
         # gearopt study {name}: {cases} cases in {n} array tasks (written by gearopt study --slurm).\n\
         #SBATCH --job-name=gearopt-study\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --output={out}/slurm-%A_%a.out\n\
         #SBATCH --cpus-per-task=2\n\
         # Each task runs its shard (from SLURM_ARRAY_TASK_ID/COUNT) into {out}/shard-K-of-{n}/.\n\
         exec {bin} study {study} --out {dirq} --quiet\n",
        name = study.name,
        cases = study.cases.len(),
        last = n - 1,
        out = dir.display(),
        bin = quote(&bin),
        study = quote(&study.file),
        dirq = quote(&dir),
    );
    let path = dir.join("study.sbatch");
    write_atomic(&path, script.as_bytes())?;
    if !quiet {
        sayln!(
            "wrote {p}\nsubmit:  sbatch {p}\nmerge when the array has finished:\n  {bin} study merge {d} --out {d}/merged",
            p = path.display(),
            bin = bin.display(),
            d = dir.display()
        );
    }
    Ok(0)
}
