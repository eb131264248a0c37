//! The launcher's view of a running robot: a subscriber on its state and
//! torque services, in a thread of its own, that keeps the few figures a
//! supervisor needs (the tick, safe mode, misses, skips, which plant and
//! which controller are publishing). It is one more reader of the services:
//! it never writes, and the loop does not wait for it.

use anyhow::{anyhow, Result};
use balbot_wire::clock::monotonic_ns;
use balbot_wire::ports::MonitorPorts;
use balbot_wire::services::ServiceNames;
use balbot_wire::state_flags;
use iceoryx2::identifiers::UniquePublisherId;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the observer drains its subscribers (well inside the 128
/// samples a subscriber holds, at 10 kHz).
const POLL: Duration = Duration::from_millis(2);

/// What the observer has seen so far.
#[derive(Debug, Clone, Copy, Default)]
pub struct Snapshot {
    /// States seen over the whole run (all plant sessions).
    pub states: u64,
    /// The newest state's seq, in the current plant session.
    pub last_seq: Option<u64>,
    /// Plant sessions seen (distinct state publishers).
    pub plant_sessions: u64,
    /// The newest state said SAFE_MODE.
    pub safe_mode: bool,
    /// States flagged DEADLINE_MISSED, and ticks the plant skipped (flagged SKIPPED gaps).
    pub misses: u64,
    pub skipped: u64,
    /// Controller sessions seen (distinct torque publishers), and the seq of
    /// the first and the newest torque of the current one.
    pub controller_sessions: u64,
    pub first_torque_seq: Option<u64>,
    pub last_torque_seq: Option<u64>,
    /// CLOCK_MONOTONIC when the newest state was seen [ns].
    pub last_state_ns: u64,
}

pub struct Observer {
    view: Arc<Mutex<Snapshot>>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl Observer {
    /// Attach to `names` (creating its services if the robot is not up yet).
    pub fn start(names: &ServiceNames) -> Result<Self> {
        let view = Arc::new(Mutex::new(Snapshot::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (names, v, s) = (names.clone(), Arc::clone(&view), Arc::clone(&stop));
        let handle = std::thread::Builder::new().name("balbot-observer".into()).spawn(move || {
            let ports = match MonitorPorts::open("launcher", &names) {
                Ok(p) => {
                    let _ = ready_tx.send(Ok(()));
                    p
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(anyhow::Error::from(e)));
                    return;
                }
            };
            let (states, torques) = (&ports.state, &ports.torque);
            let (mut plant, mut controller): (Option<UniquePublisherId>, Option<UniquePublisherId>) = (None, None);
            while !s.load(Ordering::Relaxed) {
                let mut snap = *v.lock().unwrap_or_else(|p| p.into_inner());
                while let Ok(Some(sample)) = states.receive() {
                    if plant != Some(sample.origin()) {
                        plant = Some(sample.origin());
                        snap.plant_sessions += 1;
                        snap.last_seq = None;
                    }
                    snap.states += 1;
                    if let (true, Some(prev)) = (sample.has(state_flags::SKIPPED), snap.last_seq) {
                        snap.skipped += sample.seq.saturating_sub(prev + 1);
                    }
                    snap.last_seq = Some(sample.seq);
                    snap.safe_mode = sample.has(state_flags::SAFE_MODE);
                    snap.misses += u64::from(sample.has(state_flags::DEADLINE_MISSED));
                    snap.last_state_ns = monotonic_ns();
                }
                while let Ok(Some(sample)) = torques.receive() {
                    if controller != Some(sample.origin()) {
                        controller = Some(sample.origin());
                        snap.controller_sessions += 1;
                        snap.first_torque_seq = Some(sample.seq);
                    }
                    snap.last_torque_seq = Some(sample.seq);
                }
                *v.lock().unwrap_or_else(|p| p.into_inner()) = snap;
                std::thread::sleep(POLL);
            }
        })?;
        ready_rx.recv().map_err(|_| anyhow!("the observer thread died"))??;
        Ok(Self { view, stop, handle: Some(handle) })
    }

    pub fn snapshot(&self) -> Snapshot {
        *self.view.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl Drop for Observer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
