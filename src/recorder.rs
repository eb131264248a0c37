//! `balbot run --record FILE`: the recorder is `balbot-record`, a process
//! of its own beside the loop (a subscriber: the loop never waits for it).
//! It is subscribed before the plant starts, so tick 0 is in the file, and
//! ends by itself at the plant's final state, or when the run is stopped.

use anyhow::{bail, Context, Result};
use std::io::BufRead as _;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// How long the recorder may take to finish its file once told.
const FINISH_GRACE: Duration = Duration::from_secs(5);

/// A recording must not overwrite a file unless told, and is refused
/// before any process or shared memory exists.
pub fn refuse_overwrite(file: &Path, force: bool) -> Result<()> {
    balbot_harness::output::refuse_overwrite(file, force).map_err(anyhow::Error::msg)
}

/// The running recorder.
pub struct Recorder {
    child: Child,
}

impl Recorder {
    /// Start `balbot-record` for robot `instance` and return once it is
    /// subscribed (it says `ready`), or with why it could not.
    pub fn start(file: &Path, scenario: &str, rate_hz: Option<f64>, instance: &str) -> Result<Self> {
        let binary = balbot_harness::binaries::sibling("balbot-record").map_err(anyhow::Error::msg)?;
        let mut cmd = Command::new(&binary);
        balbot_harness::child::dies_with_parent(&mut cmd);
        cmd.arg(file)
            .args(["--instance", instance, "--scenario", scenario, "--force", "--ready-line"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped());
        if let Some(r) = rate_hz {
            cmd.arg("--rate").arg(r.to_string());
        }
        let mut child = cmd.spawn().with_context(|| format!("starting {}", binary.display()))?;
        let stdout = child.stdout.take().context("the recorder's stdout")?;
        let mut line = String::new();
        std::io::BufReader::new(stdout).read_line(&mut line).context("reading the recorder's ready line")?;
        if line.trim() != "ready" {
            let status = child.wait().context("waiting for the recorder")?;
            bail!("--record {}: the recorder stopped ({})", file.display(), balbot_harness::child::describe(&status));
        }
        Ok(Self { child })
    }

    /// After the run: the recorder is told to take what is queued and
    /// finish its file (it may have ended already, at the final state).
    pub fn finish(mut self) -> Result<()> {
        let (status, _) = balbot_harness::child::terminate(&mut self.child, FINISH_GRACE)?;
        if !status.success() {
            bail!("the recorder failed ({}); its messages say why", balbot_harness::child::describe(&status));
        }
        Ok(())
    }
}
