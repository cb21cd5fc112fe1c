//! # CPU pinning of the SITL pair (`--cpu auto|none|N`, shell)
//!
//! Inputs: the `--cpu` choice and the HIL link's UDP port (the simulator's bound port, which
//! the autopilot knows as `--sim`). Output: the calling thread's CPU affinity (threads it
//! starts afterwards inherit it), via the safe `nix::sched::sched_setaffinity` wrapper (our
//! crates forbid `unsafe`). No units, no equations.
//!
//! Why: in lockstep the two processes hand one datagram back and forth, so only one of them
//! runs at any time. On the same CPU the hand-over is a plain context switch (~11 µs per
//! 250 Hz exchange all-in, ≈ 350× real time for Case 1 on the 2-core VM); on two CPUs every
//! hand-over wakes an idle vCPU, which costs 100–300 µs in this VM (measured 14–27× real
//! time), and the scheduler moves the pair between those two layouts at random.
//!
//! `auto` (the default of both binaries) picks the same CPU in both processes without any
//! message between them: the `(port mod n)`-th CPU of the process's allowed set, so pairs on
//! different ports (parallel tests) spread over the CPUs. The simulator applies `auto` only
//! in lockstep (`--speed 0`); the autopilot, which does not know the pacing, always does.

use nix::sched::{sched_getaffinity, sched_setaffinity, CpuSet};
use nix::unistd::Pid;
use std::fmt;
use std::str::FromStr;

/// The `--cpu` option.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CpuChoice {
    /// Pin to the CPU [`auto_cpu`] picks from the HIL port (default).
    #[default]
    Auto,
    /// Leave the placement to the scheduler.
    None,
    /// Pin to this CPU (its index as the kernel numbers them).
    Cpu(usize),
}

/// Why pinning could not be done.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AffinityError {
    /// The option's text is neither `auto`, `none` nor a CPU number.
    #[error("expected auto, none or a CPU number, got {0:?}")]
    Parse(String),
    /// The CPU asked for is not in this process's allowed set.
    #[error("CPU {cpu} is not available to this process (allowed: {allowed:?})")]
    NotAllowed { cpu: usize, allowed: Vec<usize> },
    /// The system call failed.
    #[error("{call} failed: {errno}")]
    Sys {
        call: &'static str,
        errno: nix::Error,
    },
}

impl FromStr for CpuChoice {
    type Err = AffinityError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "auto" => Ok(CpuChoice::Auto),
            "none" => Ok(CpuChoice::None),
            t => t
                .parse::<usize>()
                .map(CpuChoice::Cpu)
                .map_err(|_| AffinityError::Parse(s.to_string())),
        }
    }
}

impl fmt::Display for CpuChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CpuChoice::Auto => f.write_str("auto"),
            CpuChoice::None => f.write_str("none"),
            CpuChoice::Cpu(n) => write!(f, "{n}"),
        }
    }
}

/// The CPU `auto` picks for the link on `port` among `allowed` (ascending CPU numbers):
/// the `(port mod n)`-th. `None` when nothing is allowed.
pub fn auto_cpu(allowed: &[usize], port: u16) -> Option<usize> {
    if allowed.is_empty() {
        return None;
    }
    allowed.get(usize::from(port) % allowed.len()).copied()
}

/// The CPUs the calling thread may run on, ascending.
pub fn allowed_cpus() -> Result<Vec<usize>, AffinityError> {
    let set = sched_getaffinity(Pid::from_raw(0)).map_err(|errno| AffinityError::Sys {
        call: "sched_getaffinity",
        errno,
    })?;
    Ok((0..CpuSet::count())
        .filter(|&i| set.is_set(i).unwrap_or(false))
        .collect())
}

/// Resolve `choice` for the link on `port` and pin the calling thread (call it before any
/// other thread starts). Returns the CPU pinned to, or `None` for [`CpuChoice::None`].
pub fn pin(choice: CpuChoice, port: u16) -> Result<Option<usize>, AffinityError> {
    let cpu = match choice {
        CpuChoice::None => return Ok(None),
        CpuChoice::Cpu(n) => n,
        CpuChoice::Auto => {
            let allowed = allowed_cpus()?;
            match auto_cpu(&allowed, port) {
                Some(n) => n,
                None => return Ok(None),
            }
        }
    };
    let mut set = CpuSet::new();
    let not_allowed = |_| AffinityError::NotAllowed {
        cpu,
        allowed: allowed_cpus().unwrap_or_default(),
    };
    set.set(cpu).map_err(not_allowed)?;
    sched_setaffinity(Pid::from_raw(0), &set).map_err(not_allowed)?;
    Ok(Some(cpu))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_three_forms_and_rejects_others() {
        assert_eq!("auto".parse::<CpuChoice>(), Ok(CpuChoice::Auto));
        assert_eq!("none".parse::<CpuChoice>(), Ok(CpuChoice::None));
        assert_eq!(" 1 ".parse::<CpuChoice>(), Ok(CpuChoice::Cpu(1)));
        assert!(matches!(
            "-1".parse::<CpuChoice>(),
            Err(AffinityError::Parse(_))
        ));
        assert!(matches!(
            "fast".parse::<CpuChoice>(),
            Err(AffinityError::Parse(_))
        ));
        for c in [CpuChoice::Auto, CpuChoice::None, CpuChoice::Cpu(3)] {
            assert_eq!(c.to_string().parse::<CpuChoice>(), Ok(c));
        }
    }

    #[test]
    fn auto_gives_both_ends_the_same_cpu_and_spreads_ports() {
        // Given the CPUs a process may use (possibly restricted by taskset)
        let allowed = [0, 1];
        // Then both ends of the link on one port agree, and neighbouring ports alternate
        assert_eq!(auto_cpu(&allowed, 4560), Some(0));
        assert_eq!(auto_cpu(&allowed, 4561), Some(1));
        assert_eq!(auto_cpu(&[2, 5, 7], 4561), Some(5)); // 4561 mod 3 = 1: the second
        assert_eq!(auto_cpu(&[3], 4561), Some(3));
        assert_eq!(auto_cpu(&[], 4560), None);
    }

    #[test]
    fn pinning_to_an_allowed_cpu_sticks_and_a_missing_one_is_an_error() {
        // Run in a thread of its own: affinity is per thread, the test harness's is untouched.
        std::thread::spawn(|| {
            let allowed = allowed_cpus().expect("affinity readable");
            assert!(!allowed.is_empty());
            let last = *allowed.last().unwrap();
            assert_eq!(pin(CpuChoice::Cpu(last), 0), Ok(Some(last)));
            assert_eq!(allowed_cpus().unwrap(), vec![last]);
            assert_eq!(pin(CpuChoice::None, 0), Ok(None));
            let absent = CpuSet::count() + 1;
            assert!(matches!(
                pin(CpuChoice::Cpu(absent), 0),
                Err(AffinityError::NotAllowed { cpu, .. }) if cpu == absent
            ));
        })
        .join()
        .expect("pinning thread");
    }
}
