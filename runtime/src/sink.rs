//! Records leave a real-time loop through a fixed-capacity lock-free ring
//! (rtrb, single producer, single consumer) and reach the disk through a
//! writer thread at normal priority — copper-rs's split: the critical path
//! only pushes, logging and I/O happen off it.
//!
//! `push` never blocks and never allocates: when the ring is full (the disk
//! or the writer stalled for longer than the ring holds) the record is
//! dropped and counted, and the loop keeps its clock. The writer drains the
//! ring every [`DRAIN_INTERVAL`] and flushes after each drain, so a process
//! killed with SIGKILL loses at most that much of its record.

use std::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the writer empties the ring.
pub const DRAIN_INTERVAL: Duration = Duration::from_millis(10);

/// Where a writer thread puts records.
pub trait RecordWriter<T>: Send {
    fn write(&mut self, record: &T) -> io::Result<()>;
    /// After each drain: make what was written durable enough to survive a
    /// crash of this process.
    fn flush(&mut self) -> io::Result<()>;
}

/// A writer that drops every record (tests, or no output wanted).
pub struct Discard;

impl<T> RecordWriter<T> for Discard {
    fn write(&mut self, _: &T) -> io::Result<()> {
        Ok(())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// What the writer thread did, once it finished.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct WriterReport {
    pub written: u64,
    /// The first write error; records after it were drained and discarded.
    pub error: Option<String>,
}

/// The loop's end of a record stream.
pub struct RecordSink<T> {
    producer: rtrb::Producer<T>,
    dropped: u64,
    pushed: u64,
    done: Arc<AtomicBool>,
    writer: Option<JoinHandle<WriterReport>>,
}

impl<T: Send + Default + 'static> RecordSink<T> {
    /// A ring of `capacity` records, prefaulted, and its writer thread named
    /// `thread_name` (the thread drops any real-time policy and pinning it
    /// inherited: it must never compete with the loop it serves).
    pub fn spawn(thread_name: &str, capacity: usize, writer: impl RecordWriter<T> + 'static) -> io::Result<Self> {
        let (mut producer, mut consumer) = rtrb::RingBuffer::new(capacity.max(1));
        // Touch every slot once now, so the ring's pages are resident (and
        // locked, after mlockall) before the loop runs.
        while producer.push(T::default()).is_ok() {}
        while consumer.pop().is_ok() {}
        let done = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&done);
        let handle = std::thread::Builder::new()
            .name(thread_name.to_string())
            .spawn(move || drain_until_done(consumer, writer, &flag))?;
        Ok(Self { producer, dropped: 0, pushed: 0, done, writer: Some(handle) })
    }

    /// A sink whose records go nowhere.
    pub fn discard(capacity: usize) -> io::Result<Self> {
        Self::spawn("balbot-discard", capacity, Discard)
    }
}

impl<T> RecordSink<T> {
    /// Hand a record to the writer: lock-free, allocation-free, never
    /// blocks. Returns false (and counts it) when the ring is full.
    #[inline]
    pub fn push(&mut self, record: T) -> bool {
        match self.producer.push(record) {
            Ok(()) => {
                self.pushed += 1;
                true
            }
            Err(_) => {
                self.dropped += 1;
                false
            }
        }
    }

    /// Hand a record to the writer, waiting for room when the ring is full:
    /// for loops without a clock (lockstep), where waiting on the writer
    /// costs nothing and a dropped row would be a lost one. Gives up (and
    /// counts a drop) only if the writer has stopped draining for `patience`.
    pub fn push_waiting(&mut self, record: T, patience: std::time::Duration) -> bool {
        let start = std::time::Instant::now();
        let mut record = record;
        loop {
            match self.producer.push(record) {
                Ok(()) => {
                    self.pushed += 1;
                    return true;
                }
                Err(rtrb::PushError::Full(back)) => {
                    if start.elapsed() > patience {
                        self.dropped += 1;
                        return false;
                    }
                    record = back;
                    std::thread::sleep(std::time::Duration::from_micros(200));
                }
            }
        }
    }

    /// Records the ring had no room for.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Let the writer empty the ring, then stop it. Call after the loop.
    pub fn finish(&mut self) -> WriterReport {
        self.done.store(true, Ordering::Release);
        match self.writer.take().map(JoinHandle::join) {
            Some(Ok(report)) => report,
            Some(Err(_)) => WriterReport { written: 0, error: Some("the record writer thread panicked".into()) },
            None => WriterReport::default(),
        }
    }
}

impl<T> Drop for RecordSink<T> {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Release);
        if let Some(handle) = self.writer.take() {
            let _ = handle.join();
        }
    }
}

fn drain_until_done<T>(
    mut consumer: rtrb::Consumer<T>,
    mut writer: impl RecordWriter<T>,
    done: &AtomicBool,
) -> WriterReport {
    crate::realtime::demote_current_thread();
    let mut report = WriterReport::default();
    loop {
        // Read the flag first: everything pushed before it was set is in the ring now.
        let finishing = done.load(Ordering::Acquire);
        let mut wrote = false;
        while let Ok(record) = consumer.pop() {
            if report.error.is_none() {
                match writer.write(&record) {
                    Ok(()) => report.written += 1,
                    Err(e) => report.error = Some(e.to_string()),
                }
            }
            wrote = true;
        }
        if wrote && report.error.is_none() {
            if let Err(e) = writer.flush() {
                report.error = Some(e.to_string());
            }
        }
        if finishing {
            return report;
        }
        std::thread::sleep(DRAIN_INTERVAL);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    struct Collect(Arc<Mutex<Vec<u64>>>);

    impl RecordWriter<u64> for Collect {
        fn write(&mut self, r: &u64) -> io::Result<()> {
            self.0.lock().unwrap().push(*r);
            Ok(())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn every_pushed_record_is_written_in_order() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let mut sink = RecordSink::spawn("t", 1 << 16, Collect(Arc::clone(&seen))).unwrap();
        for i in 0..50_000u64 {
            assert!(sink.push(i));
        }
        let report = sink.finish();
        assert_eq!(report, WriterReport { written: 50_000, error: None });
        assert_eq!(*seen.lock().unwrap(), (0..50_000).collect::<Vec<_>>());
    }

    /// A writer that blocks fills the ring; the loop's pushes then fail fast
    /// and are counted, and nothing already in the ring is lost.
    #[test]
    fn a_full_ring_drops_and_counts_without_blocking() {
        struct Stuck(Arc<AtomicBool>, u64);
        impl RecordWriter<u64> for Stuck {
            fn write(&mut self, _: &u64) -> io::Result<()> {
                while !self.0.load(Ordering::Acquire) {
                    std::thread::sleep(Duration::from_millis(1));
                }
                self.1 += 1;
                Ok(())
            }
            fn flush(&mut self) -> io::Result<()> {
                Ok(())
            }
        }
        let release = Arc::new(AtomicBool::new(false));
        let mut sink = RecordSink::spawn("t", 8, Stuck(Arc::clone(&release), 0)).unwrap();
        let start = std::time::Instant::now();
        let accepted = (0..1000u64).filter(|i| sink.push(*i)).count() as u64;
        assert!(start.elapsed() < Duration::from_secs(5), "push must not block");
        assert!(accepted <= 9, "{accepted}");
        assert_eq!(sink.dropped(), 1000 - accepted);
        release.store(true, Ordering::Release);
        assert_eq!(sink.finish().written, accepted);
    }
}
