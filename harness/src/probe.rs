//! A reader of one robot's state stream for harnesses (benchmarks, tests,
//! fault injectors): the newest state, and waiting until a tick is reached.
//! A subscriber like any monitor; it never writes.

use balbot_wire::services::{self, ServiceError, ServiceNames, StateService};
use balbot_wire::StateSample;
use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use std::time::{Duration, Instant};

pub struct Probe {
    sub: Subscriber<ipc::Service, StateSample, ()>,
    _service: StateService,
    _node: Node<ipc::Service>,
    last: Option<StateSample>,
}

impl Probe {
    /// Attach to robot `instance` (its services are created if it is not up yet).
    pub fn attach(instance: &str) -> Result<Self, ServiceError> {
        let names = ServiceNames::new(instance)?;
        let node = services::create_node("probe", &names)?;
        let service = services::state_service(&node, &names)?;
        let sub = service.subscriber_builder().create().map_err(|e| ServiceError::Setup {
            service: names.state.clone(),
            detail: format!("probe subscriber: {e:?}"),
        })?;
        Ok(Self { sub, _service: service, _node: node, last: None })
    }

    /// The newest state seen so far.
    pub fn newest(&mut self) -> Option<StateSample> {
        while let Ok(Some(s)) = self.sub.receive() {
            self.last = Some(*s);
        }
        self.last
    }

    /// Wait until a state with seq >= `seq` was published; false after `limit`.
    pub fn wait_for(&mut self, seq: u64, limit: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < limit {
            if self.newest().is_some_and(|s| s.seq >= seq) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        false
    }
}
