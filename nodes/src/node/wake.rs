//! Waiting for samples instead of polling for them: a node loop with nothing to
//! do waits until one of its subscriptions has a sample, at most a bound (for
//! what comes without a sample: a signal, a lifecycle or parameter request, a
//! timeout of the node's own). RustDDS readers (and ros2-client's
//! `Subscription`) are mio 1 event sources: each new sample writes to a
//! socket pair the reader's `take` drains, so the wait wakes on every sample
//! that arrives after the loop last read (edge-triggered: the loop reads each
//! reader until it is empty, as the nodes' `take_all` does).

use std::time::Duration;

use ros2_client::dds::rustdds::mio1::{event::Source, Events, Interest, Poll, Token};

/// The sources a loop waits on, registered with one `Poll`.
pub struct Wake {
    poll: Option<Poll>,
    events: Events,
    sources: usize,
}

impl Wake {
    /// Registers `sources`; when `Poll` cannot be made or a source not
    /// registered (said on stderr as `node`'s), [`Wake::wait`] sleeps its bound.
    pub fn new(node: &str, sources: Vec<&mut dyn Source>) -> Wake {
        let poll = match Poll::new() {
            Ok(p) => Some(p),
            Err(e) => {
                eprintln!("[{node}] warning: no event poll ({e}): sleeping instead");
                None
            }
        };
        let mut registered = 0;
        if let Some(p) = &poll {
            for (i, s) in sources.into_iter().enumerate() {
                match p.registry().register(s, Token(i), Interest::READABLE) {
                    Ok(()) => registered += 1,
                    Err(e) => eprintln!(
                        "[{node}] warning: a subscription is not evented ({e}): it is read every {} ms",
                        IDLE_WAIT.as_millis()
                    ),
                }
            }
        }
        Wake {
            poll,
            events: Events::with_capacity(64),
            sources: registered,
        }
    }

    /// Subscriptions registered.
    pub fn sources(&self) -> usize {
        self.sources
    }

    /// Waits until a registered subscription has a new sample, or `max` has
    /// passed; with none registered, sleeps `max`. Whether a sample woke it.
    pub fn wait(&mut self, max: Duration) -> bool {
        match &mut self.poll {
            Some(p) if self.sources > 0 => match p.poll(&mut self.events, Some(max)) {
                Ok(()) => !self.events.is_empty(),
                // EINTR (a signal) and the like: the loop looks again.
                Err(_) => false,
            },
            _ => {
                std::thread::sleep(max);
                false
            }
        }
    }
}

/// The longest an idle node loop waits for a sample before it looks again at
/// what comes without one (signals, lifecycle and parameter requests, its own
/// timeouts): their latency, at 20 wake-ups a second instead of the 500 of the
/// 2 ms sleep this replaces.
pub const IDLE_WAIT: Duration = Duration::from_millis(50);
