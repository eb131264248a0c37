//! Who published a sample: what the pairing rule judges (without IPC,
//! so the core can judge it).

/// A publisher on a sample service: its iceoryx2 id (every sample carries
/// it as its origin) and the process that created its node, where
/// iceoryx2 can tell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PublisherInfo {
    /// `UniquePublisherId::value()`.
    pub id: u128,
    /// The publisher's process.
    pub pid: Option<i32>,
}
