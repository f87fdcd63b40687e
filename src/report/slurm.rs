//! A sweep as a Slurm job: an array of `tasks` shard tasks, each running
//! `catoptric sweep … --shard I/N --resume` into one shared output folder, and a merge job that
//! the submit script makes depend on the whole array (`afterok`).
//!
//! Why it is safe to kill, requeue or re-run a task: each shard appends its rows to its own
//! `sweep.shard-I-of-N.csv` atomically after every configuration (a temporary file in the same
//! folder, then a rename — atomic on one filesystem, shared ones included), and `--resume` keeps
//! the rows of the same sweep definition and runs only the missing configurations. The merge
//! refuses (exit code 2) while a shard is missing or was made by another sweep definition.

use crate::files::write_atomically;
use std::path::{Path, PathBuf};

/// What the job runs.
#[derive(Clone, Debug)]
pub struct SlurmJob {
    /// The `catoptric` binary (absolute).
    pub exe: PathBuf,
    /// The scene file (absolute).
    pub scene: PathBuf,
    /// The sweep's output folder (absolute), shared by the tasks.
    pub out: PathBuf,
    /// The sweep's options (`--tessellation …`, `--repeats …`), passed to every task.
    pub sweep_args: Vec<String>,
    /// Array tasks: shard I of N runs configurations I, I + N, I + 2N, …
    pub tasks: usize,
}

/// A word for a POSIX shell, quoted where it needs it.
fn sh(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "/._-,:=+@%".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

fn path_word(p: &Path) -> String {
    sh(&p.to_string_lossy())
}

/// Writes `sweep.sbatch`, `merge.sbatch`, `submit.sh` and `README.md` into `dir` (created, with
/// `logs/` for the tasks' output); returns the path of `submit.sh`.
pub fn write_job(dir: &Path, job: &SlurmJob) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir.join("logs"))?;
    let dir = std::path::absolute(dir)?;
    let exe = path_word(&job.exe);
    let scene = path_word(&job.scene);
    let out = path_word(&job.out);
    let logs = path_word(&dir.join("logs"));
    let args: Vec<String> = job.sweep_args.iter().map(|a| sh(a)).collect();
    let n = job.tasks;
    let array = format!(
        "#!/bin/bash
# One shard of the sweep per array task (catoptric sweep --slurm wrote this file).
#SBATCH --job-name=catoptric-sweep
#SBATCH --array=0-{last}
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --requeue
#SBATCH --output={logs}/sweep-%A_%a.out
##SBATCH --partition=YOUR_PARTITION
set -euo pipefail
# The sweep's threads: the task's CPUs.
export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-1}}\"
exec {exe} sweep {scene} {args} --out {out} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" --resume
",
        last = n - 1,
        args = args.join(" "),
    );
    let merge = format!(
        "#!/bin/bash
# Joins the shards into sweep.csv, sweep.md, sweep.html (catoptric sweep --slurm wrote this file).
#SBATCH --job-name=catoptric-sweep-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output={logs}/merge-%j.out
##SBATCH --partition=YOUR_PARTITION
set -euo pipefail
exec {exe} sweep {scene} --merge --out {out}
"
    );
    let submit = format!(
        "#!/bin/bash
# Submits the array, then the merge to run once every task has succeeded.
set -euo pipefail
cd {dir}
array=$(sbatch --parsable sweep.sbatch)
array=${{array%%;*}}
merge=$(sbatch --parsable --dependency=afterok:\"$array\" merge.sbatch)
merge=${{merge%%;*}}
echo \"array job $array ({n} tasks) -> merge job $merge; results in {out}\"
",
        dir = path_word(&dir),
    );
    let readme = format!(
        "# A catoptric sweep as a Slurm job

- `bash submit.sh` submits `sweep.sbatch` (an array of {n} tasks, shard I of {n} each) and
  `merge.sbatch` after it (`--dependency=afterok`). The results go to `{out}`.
- Change in both `.sbatch` files what your cluster needs: `--partition` (remove one `#` from
  `##SBATCH --partition`), `--time`, `--cpus-per-task` (the sweep runs that many threads).
- A task that is killed or pre-empted is requeued (`--requeue`) and resumes: every finished
  configuration is already in its shard file. A task that failed can be run alone,
  `sbatch --array=I sweep.sbatch`, and the merge again with `sbatch merge.sbatch`.
- The merge refuses (exit code 2) while a shard is missing or comes from another sweep.
- Logs: `logs/`.
",
        out = job.out.display()
    );
    write_atomically(&dir.join("sweep.sbatch"), array.as_bytes())?;
    write_atomically(&dir.join("merge.sbatch"), merge.as_bytes())?;
    let submit_path = dir.join("submit.sh");
    write_atomically(&submit_path, submit.as_bytes())?;
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&submit_path, std::fs::Permissions::from_mode(0o755))?;
    write_atomically(&dir.join("README.md"), readme.as_bytes())?;
    Ok(submit_path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_quoted_for_the_shell_where_needed() {
        assert_eq!(sh("/a/b-c.toml"), "/a/b-c.toml");
        assert_eq!(sh("2,4,8"), "2,4,8");
        assert_eq!(sh("a b"), "'a b'");
        assert_eq!(sh("it's"), r"'it'\''s'");
        assert_eq!(sh(""), "''");
    }

    #[test]
    fn the_array_runs_every_shard_with_resume_and_the_merge_after_it() {
        let dir = tempfile::tempdir().unwrap();
        let job = SlurmJob {
            exe: "/opt/catoptric".into(),
            scene: "/s/my scene.toml".into(),
            out: "/shared/out".into(),
            sweep_args: vec!["--tessellation".into(), "2,3,4".into()],
            tasks: 4,
        };
        let submit = write_job(dir.path(), &job).unwrap();
        let array = std::fs::read_to_string(dir.path().join("sweep.sbatch")).unwrap();
        assert!(array.contains("#SBATCH --array=0-3\n"), "{array}");
        assert!(array.contains("#SBATCH --requeue\n"));
        assert!(array.contains(
            "exec /opt/catoptric sweep '/s/my scene.toml' --tessellation 2,3,4 --out /shared/out --shard \"${SLURM_ARRAY_TASK_ID}/4\" --resume\n"
        ), "{array}");
        let merge = std::fs::read_to_string(dir.path().join("merge.sbatch")).unwrap();
        assert!(merge.contains("sweep '/s/my scene.toml' --merge --out /shared/out\n"));
        let s = std::fs::read_to_string(&submit).unwrap();
        assert!(s.contains("--dependency=afterok:\"$array\" merge.sbatch"));
        assert!(dir.path().join("logs").is_dir());
    }
}
