//! Files the front ends are given (the C ABI's and the CLI's configuration can name a weights
//! file for the network model). The core reads no files: it takes the weights as a value
//! (`Agent::with_network`, `AnyAgent::with_network`); this module turns a path into that
//! value, refusing what is not a regular file of sensible size before opening it, so that a
//! FIFO cannot block and `/dev/zero` cannot exhaust memory.

use crate::any_agent::AnyAgent;
use crate::config::{Config, HumanModelKind};
use crate::error::{Error, Result};
use crate::estimate::network::default_weights;
use crate::nn::MlpWeights;
use std::fs::File;
use std::io::Read;
use std::path::Path;

/// Largest weights file read (bytes); the built-in one is about 140 kB.
pub const MAX_WEIGHTS_BYTES: u64 = 16 << 20;

/// Reads and validates the weights file at `path` (named `network.weights` in errors).
pub fn read_weights(path: &str) -> Result<MlpWeights> {
    read_weights_from(Path::new(path), &format!("network.weights = `{path}`"))
}

/// Reads and validates the weights file at `path`; errors start with `named` (the setting or
/// resource that named the file). Opened without blocking and checked on the open handle,
/// so that a FIFO put in place between a check and the open cannot block either.
pub fn read_weights_from(path: &Path, named: &str) -> Result<MlpWeights> {
    let fail = |why: String| Error::Weights(format!("{named}: {why}"));
    let file = open_nonblocking(path).map_err(|e| fail(format!("cannot read it: {e}")))?;
    let meta = file
        .metadata()
        .map_err(|e| fail(format!("cannot read it: {e}")))?;
    if !meta.is_file() {
        return Err(fail(
            "not a regular file (a directory, FIFO, socket or device)".into(),
        ));
    }
    if meta.len() > MAX_WEIGHTS_BYTES {
        return Err(fail(format!(
            "{} bytes, more than the {MAX_WEIGHTS_BYTES} a weights file may have",
            meta.len()
        )));
    }
    let mut text = String::new();
    file.take(MAX_WEIGHTS_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| fail(format!("cannot read it: {e}")))?;
    if text.len() as u64 > MAX_WEIGHTS_BYTES {
        return Err(fail("grew past the size limit while being read".into()));
    }
    MlpWeights::from_json(&text).map_err(|e| fail(e.to_string()))
}

/// Opens `path` for reading; on Unix with O_NONBLOCK, which makes opening a FIFO without a
/// writer return at once (for a regular file it changes nothing).
fn open_nonblocking(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    options.open(path)
}

/// The weights `config` asks for: `network.weights` read from disk, or the built-in ones.
pub fn configured_weights(config: &Config) -> Result<MlpWeights> {
    if config.network.weights.is_empty() {
        default_weights()
    } else {
        read_weights(&config.network.weights)
    }
}

/// An agent for `config`, reading its weights file first when it names one.
pub fn agent_for(config: Config) -> Result<AnyAgent> {
    if config.model == HumanModelKind::Mlp && !config.network.weights.is_empty() {
        config.validate()?;
        let weights = configured_weights(&config)?;
        AnyAgent::with_network(config, &weights)
    } else {
        AnyAgent::new(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reason(path: &str) -> String {
        match read_weights(path) {
            Err(Error::Weights(m)) => m,
            other => panic!("{path}: expected a weights error, got {other:?}"),
        }
    }

    #[test]
    fn only_regular_files_of_sensible_size_are_read() {
        assert!(reason("/dev/zero").contains("not a regular file"));
        assert!(reason("/").contains("not a regular file"));
        assert!(reason("/nonexistent/weights.json").contains("cannot read"));
        let dir = std::env::temp_dir().join(format!("safehri-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.json");
        let f = std::fs::File::create(&big).unwrap();
        f.set_len(MAX_WEIGHTS_BYTES + 1).unwrap();
        assert!(reason(big.to_str().unwrap()).contains("more than"));
        let good = dir.join("good.json");
        std::fs::write(&good, crate::estimate::network::DEFAULT_WEIGHTS_JSON).unwrap();
        let w = read_weights(good.to_str().unwrap()).unwrap();
        assert_eq!(w, default_weights().unwrap());
        let bad = dir.join("bad.json");
        std::fs::write(&bad, "{\"format\": 3}").unwrap();
        let m = reason(bad.to_str().unwrap());
        assert!(m.starts_with("network.weights = `"), "{m}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = std::env::temp_dir().join(format!("safehri-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("w.json");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo failed");
        // In a thread with a deadline: a read that blocks fails the test instead of hanging it.
        let path = fifo.to_str().unwrap().to_string();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(reason(&path));
        });
        let why = rx
            .recv_timeout(std::time::Duration::from_secs(5))
            .expect("reading a FIFO blocked");
        assert!(why.contains("not a regular file"), "{why}");
        assert!(why.starts_with("network.weights = `"), "{why}");
        // The same for the file opened directly (no check before the open to rely on).
        let why = read_weights_from(&fifo, "resources/mlp_weights.json").unwrap_err();
        assert!(why
            .to_string()
            .contains("resources/mlp_weights.json: not a regular file"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
