//! How every lnt binary ends: a clear message naming the problem, and an exit code that tells
//! bad input (2) from a failure at run time (1) and from a run stopped early by a signal (SIGINT, SIGTERM, SIGHUP, SIGQUIT)
//! (130, the shell's code for Ctrl-C).

use std::fmt;
use std::process::ExitCode;

/// Why a command failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Failure {
    /// Bad input from the user: flags, a config, a layout or checkpoint file. Exit code 2.
    Input(String),
    /// Something failed while running (I/O, a lost peer). Exit code 1.
    Runtime(String),
    /// A signal (SIGINT, SIGTERM, SIGHUP, SIGQUIT) stopped the command before its end, after it saved what it had (the
    /// message says what, and how to go on). Exit code 130.
    Stopped(String),
}

impl Failure {
    /// The process exit code for this failure.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Input(_) => 2,
            Failure::Runtime(_) => 1,
            Failure::Stopped(_) => 130,
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Input(m) | Failure::Runtime(m) | Failure::Stopped(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for Failure {}

/// Bad input: exit code 2.
macro_rules! input_errors {
    ($($t:ty),*) => {$(
        impl From<$t> for Failure {
            fn from(e: $t) -> Self {
                Failure::Input(e.to_string())
            }
        }
    )*};
}

input_errors!(
    crate::train_config::ConfigError,
    crate::checkpoint::CheckpointError,
    crate::ipc::BadRunName,
    lnt_envs::task::TaskError,
    lnt_controller::ConfigError
);

/// A failure of shared-memory communication while running: exit code 1.
impl From<crate::ipc::IpcError> for Failure {
    fn from(e: crate::ipc::IpcError) -> Self {
        Failure::Runtime(e.0)
    }
}

/// Prints `error: ...` for a failure and turns the result into the process's exit code.
pub fn finish(result: Result<(), Failure>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            let what = if matches!(f, Failure::Stopped(_)) {
                "stopped"
            } else {
                "error"
            };
            crate::tell!("{what}: {f}");
            ExitCode::from(f.exit_code())
        }
    }
}

/// Writes `text` to standard output. A closed pipe (`lnt ... | head`) is not an error: the
/// reader has what it wanted, so the rest is dropped instead of panicking as `println!` would.
pub fn say(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|()| out.flush());
}

/// Writes `text` and a newline to standard error. A terminal that is gone (the SSH connection
/// closed, SIGHUP) is not an error: a run stopping then must still save itself, where
/// `eprintln!` would panic.
pub fn tell(text: &str) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = err
        .write_all(text.as_bytes())
        .and_then(|()| err.write_all(b"\n"))
        .and_then(|()| err.flush());
}

/// [`tell`] with `format!`'s arguments: `eprintln!` that never panics.
#[macro_export]
macro_rules! tell {
    ($($arg:tt)*) => {
        $crate::cli::tell(&format!($($arg)*))
    };
}

/// A binary's command line as users meet it: usage lines name `deploy/lnt` when it started the
/// binary (`bench-nn` reads `bench nn` there, as the script spells it), and every flag's value may start with a minus, so
/// that `--seed -1` is refused by the flag's own parser, which says what it expects, instead of
/// as an unknown argument.
pub fn command_line(cmd: clap::Command, default: &str) -> clap::Command {
    fn negatives(cmd: clap::Command) -> clap::Command {
        cmd.mut_args(|a| {
            if a.get_action().takes_values() {
                a.allow_negative_numbers(true)
            } else {
                a
            }
        })
        .mut_subcommands(negatives)
    }
    let program = program_name(default);
    let named = if std::env::var_os("LNT_PROG").is_some() {
        cmd.mut_subcommands(|sub| match sub.get_name().strip_prefix("bench-") {
            Some(what) => {
                let usage = format!("{program} bench {what} [OPTIONS]");
                sub.override_usage(usage)
            }
            None => sub,
        })
    } else {
        cmd
    };
    negatives(named.bin_name(program))
}

/// The program name to show in usage lines: `LNT_PROG` (set by `deploy/lnt`) or `default`.
pub fn program_name(default: &str) -> String {
    std::env::var("LNT_PROG").unwrap_or_else(|_| default.to_string())
}

/// `YYYYmmdd-HHMMSS` in UTC, for default run directory names.
pub fn utc_stamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamps_look_like_dates() {
        let s = utc_stamp();
        assert_eq!(s.len(), 15, "{s}");
        assert!(s.starts_with("20") && s.as_bytes()[8] == b'-', "{s}");
    }

    #[test]
    fn input_failures_exit_2_and_runtime_failures_1() {
        assert_eq!(Failure::Input("x".into()).exit_code(), 2);
        assert_eq!(Failure::Runtime("y".into()).exit_code(), 1);
        assert_eq!(Failure::Input("bad layout".into()).to_string(), "bad layout");
    }
}
