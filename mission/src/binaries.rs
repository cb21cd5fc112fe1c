//! # Finding (or building) the SITL binaries `sim_bridge` and `autopilot`
//!
//! Inputs: `$SLUNG_BIN_DIR`, the running executable's path, the workspace this `mission` was
//! built from, `$CARGO`/`cargo`. Output: the directory holding both binaries, or an error
//! that names the exact command that makes them.
//!
//! `mission sitl` and `mission fly` start the two binaries; a newcomer who types
//! `cargo run --release -p mission -- sitl` on a clean clone has built `mission` only. The
//! order, first match wins:
//!
//! 1. `$SLUNG_BIN_DIR` when set: the user chose it, so only there (missing → error, never
//!    a silent fallback to other binaries).
//! 2. This executable lives in a cargo target directory of a checkout of this workspace
//!    (`<root>/target/<profile>/mission`, or `…/<profile>/deps/<test>` for tests) and cargo
//!    runs: `cargo build --profile <profile> … --bins` in `<root>`, then that profile
//!    directory. A no-op (well under a second) when they are up to date; after a `git pull`
//!    or an edit it rebuilds them, so the stack never runs stale binaries beside a fresh
//!    `mission`. A failed build is an error (a stale binary is not used instead).
//!    Which packages: cargo resolves features per invocation, and a build with another
//!    feature set compiles a second copy of the affected dependencies (minutes). So the
//!    build matches the one that most likely made this executable: for `mission` itself
//!    (`cargo run -p mission`) `-p sim_bridge -p autopilot -p mission`; for a test
//!    executable (`target/<profile>/deps/`) `--workspace`, as `tools/test.sh` and the
//!    team's `cargo build --profile ci --workspace --bins` build them.
//! 3. The executable's own directory (an install: `cargo install` or a copied `bin/`).
//! 4. `<root>/target/{ci,release,debug}` (first that holds both).
//!
//! The search ([`plan`]) is a pure function of its inputs, tested below; [`find_or_build`]
//! runs it (once per process: tests call it from many threads).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

pub use crate::sitl::{AUTOPILOT_BIN, SIM_BIN};

/// Both binaries, in start order.
pub const SITL_BINS: [&str; 2] = [SIM_BIN, AUTOPILOT_BIN];
/// The environment variable naming a directory of prebuilt binaries.
pub const BIN_DIR_ENV: &str = "SLUNG_BIN_DIR";

/// Why the binaries are not available.
#[derive(Debug, thiserror::Error)]
pub enum LocateError {
    /// `$SLUNG_BIN_DIR` is set but lacks a binary.
    #[error("{BIN_DIR_ENV}={} has no {name}: build it with `{command}` and point {BIN_DIR_ENV} at target/release (or unset {BIN_DIR_ENV} to let mission find or build them)", .dir.display())]
    NotInBinDir {
        /// The directory.
        dir: PathBuf,
        /// The missing binary.
        name: &'static str,
        /// The command that builds it.
        command: String,
    },
    /// cargo ran and failed.
    #[error("building the SITL binaries failed ({status}): `{command}` in {}; fix the build, or set {BIN_DIR_ENV} to a directory holding sim_bridge and autopilot", .root.display())]
    BuildFailed {
        /// The command.
        command: String,
        /// The workspace root it ran in.
        root: PathBuf,
        /// cargo's exit status.
        status: String,
    },
    /// Nowhere to be found and nothing to build them with.
    #[error("sim_bridge and autopilot not found (looked in {}); build them with `{command}`{}, or set {BIN_DIR_ENV} to the directory holding them", looked_in(.searched), .root.as_ref().map(|r| format!(" in {}", r.display())).unwrap_or_default())]
    NotFound {
        /// Directories searched.
        searched: Vec<PathBuf>,
        /// The command that builds them.
        command: String,
        /// The workspace root, when known.
        root: Option<PathBuf>,
    },
}

fn looked_in(dirs: &[PathBuf]) -> String {
    dirs.iter()
        .map(|d| d.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// What the search sees of the world: the inputs of [`plan`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SearchInputs {
    /// `$SLUNG_BIN_DIR`.
    pub bin_dir_env: Option<PathBuf>,
    /// The running executable.
    pub exe: Option<PathBuf>,
    /// The workspace `mission` was compiled from (`CARGO_MANIFEST_DIR/..`).
    pub built_from: PathBuf,
}

impl SearchInputs {
    /// This process's inputs.
    pub fn current() -> Self {
        Self {
            bin_dir_env: std::env::var_os(BIN_DIR_ENV)
                .filter(|v| !v.is_empty())
                .map(PathBuf::from),
            exe: std::env::current_exe().ok(),
            built_from: Path::new(env!("CARGO_MANIFEST_DIR"))
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_default(),
        }
    }
}

/// A cargo build of the binaries: where, which profile, the command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BuildStep {
    /// The workspace root (cargo's working directory).
    pub root: PathBuf,
    /// Cargo profile (`dev`, `release`, `ci`, …).
    pub profile: String,
    /// Where the binaries land (`<target>/<profile dir>`).
    pub out_dir: PathBuf,
    /// Build the whole workspace's binaries (for a test executable) instead of the three
    /// packages (for `mission`).
    pub workspace: bool,
}

impl BuildStep {
    /// cargo's arguments.
    pub fn args(&self) -> Vec<String> {
        if self.workspace {
            workspace_build_args(&self.profile)
        } else {
            build_args(&self.profile)
        }
    }

    /// The command as a user types it.
    pub fn command_line(&self) -> String {
        format!("cargo {}", self.args().join(" "))
    }
}

fn profile_args(profile: &str) -> Vec<String> {
    let mut a = vec!["build".to_string()];
    if profile == "release" {
        a.push("--release".into());
    } else if profile != "dev" {
        a.extend(["--profile".into(), profile.to_string()]);
    }
    a
}

fn build_args(profile: &str) -> Vec<String> {
    let mut a = profile_args(profile);
    for p in [SIM_BIN, AUTOPILOT_BIN, "mission"] {
        a.extend(["-p".into(), p.into()]);
    }
    a.push("--bins".into());
    a
}

fn workspace_build_args(profile: &str) -> Vec<String> {
    let mut a = profile_args(profile);
    a.extend(["--workspace".into(), "--bins".into()]);
    a
}

/// What to do, in order: the result of [`plan`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Plan {
    /// Use `$SLUNG_BIN_DIR` (checked by the caller).
    EnvDir(PathBuf),
    /// Build, then use [`BuildStep::out_dir`]; the directories after it are searched when
    /// cargo cannot be run at all.
    Build(BuildStep, Vec<PathBuf>),
    /// Search these directories.
    Search(Vec<PathBuf>),
}

/// Whether `root` is a checkout of this workspace (its manifest and both binaries' crates).
pub fn is_workspace_root(root: &Path) -> bool {
    root.join("Cargo.toml").is_file()
        && root.join(SIM_BIN).join("Cargo.toml").is_file()
        && root.join(AUTOPILOT_BIN).join("Cargo.toml").is_file()
}

/// The cargo profile directory an executable sits in (`…/<p>/mission`, or
/// `…/<p>/deps/<test>`: then `true`), where the profile directory's parent is a cargo
/// target directory (cargo writes `CACHEDIR.TAG` there).
fn profile_dir_of(exe: &Path) -> Option<(PathBuf, bool)> {
    let mut dir = exe.parent()?;
    let in_deps = dir
        .file_name()
        .is_some_and(|n| n == "deps" || n == "examples");
    if in_deps {
        dir = dir.parent()?;
    }
    let target = dir.parent()?;
    target
        .join("CACHEDIR.TAG")
        .is_file()
        .then(|| (dir.to_path_buf(), in_deps))
}

/// The cargo profile whose output directory is named `dir_name`.
fn profile_of_dir(dir_name: &str) -> String {
    match dir_name {
        "debug" => "dev".to_string(),
        other => other.to_string(),
    }
}

/// The search order for `inputs` (see the module header). Looks at the file system only to
/// recognise a target directory and a workspace checkout.
pub fn plan(inputs: &SearchInputs) -> Plan {
    if let Some(d) = &inputs.bin_dir_env {
        return Plan::EnvDir(d.clone());
    }
    let mut dirs: Vec<PathBuf> = Vec::new();
    let push = |d: PathBuf, dirs: &mut Vec<PathBuf>| {
        if !dirs.contains(&d) {
            dirs.push(d);
        }
    };
    let (profile_dir, in_deps) = match inputs.exe.as_deref().and_then(profile_dir_of) {
        Some((d, in_deps)) => (Some(d), in_deps),
        None => (None, false),
    };
    // The checkout whose target directory holds this executable, else the one it was
    // compiled from.
    let root = profile_dir
        .as_deref()
        .and_then(|d| d.parent()?.parent())
        .filter(|r| is_workspace_root(r))
        .map(Path::to_path_buf)
        .or_else(|| is_workspace_root(&inputs.built_from).then(|| inputs.built_from.clone()));
    if let Some(exe_dir) = inputs.exe.as_deref().and_then(Path::parent) {
        push(
            profile_dir.clone().unwrap_or(exe_dir.to_path_buf()),
            &mut dirs,
        );
    }
    if let Some(r) = &root {
        for p in ["ci", "release", "debug"] {
            push(r.join("target").join(p), &mut dirs);
        }
    }
    match (profile_dir, root) {
        (Some(pd), Some(root)) => {
            let profile = profile_of_dir(&pd.file_name().unwrap_or_default().to_string_lossy());
            Plan::Build(
                BuildStep {
                    root,
                    profile,
                    out_dir: pd,
                    workspace: in_deps,
                },
                dirs,
            )
        }
        _ => Plan::Search(dirs),
    }
}

/// The directory among `dirs` holding every one of `names`.
pub fn first_holding(dirs: &[PathBuf], names: &[&str]) -> Option<PathBuf> {
    dirs.iter()
        .find(|d| names.iter().all(|n| d.join(n).is_file()))
        .cloned()
}

/// Where the binaries are without building anything: `$SLUNG_BIN_DIR`, else the first of
/// the searched directories holding both, else the executable's directory (so an error
/// names it). The default of [`crate::sitl::StackSpec::bin_dir`].
pub fn search_dir() -> PathBuf {
    match plan(&SearchInputs::current()) {
        Plan::EnvDir(d) => d,
        Plan::Build(step, dirs) => first_holding(&dirs, &SITL_BINS).unwrap_or(step.out_dir),
        Plan::Search(dirs) => first_holding(&dirs, &SITL_BINS)
            .or_else(|| dirs.first().cloned())
            .unwrap_or_default(),
    }
}

/// The command that builds the binaries for someone who has none (the profile of this
/// executable when it sits in a target directory, else `--release`).
pub fn build_command_hint() -> String {
    match plan(&SearchInputs::current()) {
        Plan::Build(step, _) => step.command_line(),
        _ => format!("cargo {}", build_args("release").join(" ")),
    }
}

/// The directory holding `sim_bridge` and `autopilot`, built first when this executable
/// comes from a checkout's target directory (see the module header). cargo's own output
/// (compiling, errors) goes to this process's stderr. Runs the search once per process;
/// later calls return the first answer.
pub fn find_or_build() -> Result<PathBuf, LocateError> {
    static DONE: Mutex<Option<PathBuf>> = Mutex::new(None);
    let mut done = DONE.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(d) = done.as_ref() {
        return Ok(d.clone());
    }
    let d = locate(&SearchInputs::current())?;
    *done = Some(d.clone());
    Ok(d)
}

fn locate(inputs: &SearchInputs) -> Result<PathBuf, LocateError> {
    let searched = match plan(inputs) {
        Plan::EnvDir(dir) => {
            for name in SITL_BINS {
                if !dir.join(name).is_file() {
                    return Err(LocateError::NotInBinDir {
                        dir,
                        name,
                        command: format!("cargo {}", build_args("release").join(" ")),
                    });
                }
            }
            return Ok(dir);
        }
        Plan::Build(step, dirs) => {
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            eprintln!(
                "mission: {} (in {}; keeps sim_bridge and autopilot in step with this checkout; set {BIN_DIR_ENV} to use other binaries)",
                step.command_line(),
                step.root.display()
            );
            match Command::new(&cargo)
                .args(step.args())
                .current_dir(&step.root)
                .status()
            {
                Ok(s) if s.success() => {
                    if first_holding(std::slice::from_ref(&step.out_dir), &SITL_BINS).is_some() {
                        return Ok(step.out_dir);
                    }
                    // A target directory elsewhere (CARGO_TARGET_DIR, a cross target):
                    // the search below.
                    dirs
                }
                Ok(s) => {
                    return Err(LocateError::BuildFailed {
                        command: step.command_line(),
                        root: step.root,
                        status: s.to_string(),
                    })
                }
                Err(e) => {
                    eprintln!(
                        "mission: cannot run {}: {e}; looking for built binaries",
                        Path::new(&cargo).display()
                    );
                    dirs
                }
            }
        }
        Plan::Search(dirs) => dirs,
    };
    if let Some(d) = first_holding(&searched, &SITL_BINS) {
        return Ok(d);
    }
    let root = match plan(inputs) {
        Plan::Build(step, _) => Some(step.root),
        _ => is_workspace_root(&inputs.built_from).then(|| inputs.built_from.clone()),
    };
    Err(LocateError::NotFound {
        searched,
        command: format!("cargo {}", build_args("release").join(" ")),
        root,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch tree: `<root>/{Cargo.toml, sim_bridge/Cargo.toml, autopilot/Cargo.toml}`,
    /// `<root>/target/CACHEDIR.TAG`.
    fn checkout(tag: &str) -> PathBuf {
        let root =
            std::env::temp_dir().join(format!("slung-binaries-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        for d in [SIM_BIN, AUTOPILOT_BIN, "target/release/deps", "target/ci"] {
            std::fs::create_dir_all(root.join(d)).unwrap();
        }
        for f in [
            "Cargo.toml",
            "sim_bridge/Cargo.toml",
            "autopilot/Cargo.toml",
            "target/CACHEDIR.TAG",
        ] {
            std::fs::write(root.join(f), "").unwrap();
        }
        root
    }

    fn inputs(exe: Option<PathBuf>, env: Option<PathBuf>) -> SearchInputs {
        SearchInputs {
            bin_dir_env: env,
            exe,
            built_from: PathBuf::from("/nonexistent-slung-checkout"),
        }
    }

    #[test]
    fn slung_bin_dir_wins_and_is_the_only_place_looked_at() {
        let root = checkout("env");
        let i = inputs(
            Some(root.join("target/release/mission")),
            Some(PathBuf::from("/opt/slung/bin")),
        );
        assert_eq!(plan(&i), Plan::EnvDir(PathBuf::from("/opt/slung/bin")));
        let e = locate(&i).unwrap_err().to_string();
        assert!(
            e.contains("SLUNG_BIN_DIR=/opt/slung/bin has no sim_bridge"),
            "{e}"
        );
        assert!(
            e.contains("cargo build --release -p sim_bridge -p autopilot -p mission --bins"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_mission_in_a_checkouts_target_builds_its_own_profile() {
        // Given `cargo run --release -p mission` in a clean clone, Then the plan is a release
        // build of both binaries in the checkout, used from target/release.
        let root = checkout("release");
        let Plan::Build(step, dirs) =
            plan(&inputs(Some(root.join("target/release/mission")), None))
        else {
            panic!("expected a build")
        };
        assert_eq!(step.root, root);
        assert_eq!(step.profile, "release");
        assert_eq!(step.out_dir, root.join("target/release"));
        assert_eq!(
            step.command_line(),
            "cargo build --release -p sim_bridge -p autopilot -p mission --bins"
        );
        assert_eq!(dirs[0], root.join("target/release"));
        assert!(dirs.contains(&root.join("target/ci")));
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_test_executable_in_deps_builds_the_profile_it_was_built_with() {
        let root = checkout("deps");
        let exe = root.join("target/ci/deps/sitl_e2e-0123abcd");
        let Plan::Build(step, _) = plan(&inputs(Some(exe), None)) else {
            panic!("expected a build")
        };
        assert_eq!(step.profile, "ci");
        assert_eq!(step.out_dir, root.join("target/ci"));
        // (the whole workspace: the feature set tools/test.sh builds them with)
        assert_eq!(
            step.command_line(),
            "cargo build --profile ci --workspace --bins"
        );
        let exe = root.join("target/debug/mission");
        std::fs::create_dir_all(root.join("target/debug")).unwrap();
        let Plan::Build(step, _) = plan(&inputs(Some(exe), None)) else {
            panic!("expected a build")
        };
        assert_eq!(step.profile, "dev");
        assert_eq!(
            step.command_line(),
            "cargo build -p sim_bridge -p autopilot -p mission --bins"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn an_installed_mission_only_searches_and_names_the_command() {
        // Given a mission outside any target directory and no checkout, Then nothing is
        // built and the error says which command makes the binaries.
        let dir = std::env::temp_dir().join(format!("slung-binaries-inst-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let i = inputs(Some(dir.join("mission")), None);
        assert_eq!(plan(&i), Plan::Search(vec![dir.clone()]));
        let e = locate(&i).unwrap_err().to_string();
        assert!(e.contains("sim_bridge and autopilot not found"), "{e}");
        assert!(e.contains(&dir.display().to_string()), "{e}");
        assert!(
            e.contains("cargo build --release -p sim_bridge -p autopilot -p mission --bins"),
            "{e}"
        );
        assert!(e.contains("SLUNG_BIN_DIR"), "{e}");
        // Once both binaries sit beside it, that directory is used.
        for b in SITL_BINS {
            std::fs::write(dir.join(b), "").unwrap();
        }
        assert_eq!(locate(&i).unwrap(), dir);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_installed_mission_falls_back_to_the_checkouts_target_dirs() {
        // Given a mission outside a target directory but compiled from a checkout whose
        // target/ci holds the binaries, Then those are found.
        let root = checkout("fallback");
        for b in SITL_BINS {
            std::fs::write(root.join("target/ci").join(b), "").unwrap();
        }
        let i = SearchInputs {
            bin_dir_env: None,
            exe: Some(PathBuf::from("/nonexistent-slung-bin/mission")),
            built_from: root.clone(),
        };
        assert_eq!(locate(&i).unwrap(), root.join("target/ci"));
        let _ = std::fs::remove_dir_all(&root);
    }
}
