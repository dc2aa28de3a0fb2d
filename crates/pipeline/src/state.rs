//! The pipeline's state machine: one enum, one transition function.
//!
//! ```text
//!            ┌─ Waiting / NewReference ─┐                 ┌─ Localised ─┐
//!            ▼                          │                 ▼             │
//!   ──▶ Bootstrapping ─────────────────┴── Initialised ──▶ Tracking ────┘
//!            ▲                                         │      ▲
//!            │ Lost (fewer than two poses: no speed)   │      │ Initialised
//!            └─────────────────────────────────────────┤      │
//!                                                      ▼      │
//!                      Lost (with the speed) ──▶ Reinitialising ◀─ Waiting / NewReference
//! ```

use crate::bootstrap::{Bootstrap, Outcome};
use crate::frame::FrameStatus;

/// Where the pipeline is between two frames.
#[derive(Debug)]
pub(crate) enum State {
    /// No map yet: waiting for a second keyframe with enough parallax. Frames get the
    /// rotation from the reference at the reference's position.
    Bootstrapping(Bootstrap),
    /// Localising against the map.
    Tracking,
    /// Tracking was lost: bootstrapping a new map from the frame of the loss. Frames keep the
    /// velocity of before the loss, and the new map is scaled by its speed.
    Reinitialising {
        /// The new map's bootstrap.
        bootstrap: Bootstrap,
        /// Translation per frame before the loss.
        speed: f64,
    },
}

/// What a frame's step found: the input of the transition.
#[derive(Debug)]
pub(crate) enum Event {
    /// Bootstrapping: not enough parallax yet.
    Waiting,
    /// Bootstrapping: the reference lost its corners or waited too long, and this frame is
    /// the new reference.
    NewReference {
        /// The reference given up.
        old_reference: usize,
    },
    /// A map was initialised on this frame.
    Initialised,
    /// Localised against the map.
    Localised,
    /// Too few localisation inliers.
    Lost {
        /// A bootstrap with this frame as its reference.
        bootstrap: Bootstrap,
        /// Translation per frame before the loss; `None` with fewer than two poses.
        speed: Option<f64>,
    },
}

impl From<Outcome> for Event {
    fn from(outcome: Outcome) -> Self {
        match outcome {
            Outcome::Waiting => Event::Waiting,
            Outcome::NewReference { old_reference } => Event::NewReference { old_reference },
            Outcome::Initialised => Event::Initialised,
        }
    }
}

impl Event {
    /// The status of the frame on which the event happened.
    pub fn status(&self) -> FrameStatus {
        match self {
            Event::Waiting | Event::NewReference { .. } => FrameStatus::Bootstrapping,
            Event::Initialised => FrameStatus::Initialised,
            Event::Localised => FrameStatus::Tracked,
            Event::Lost { .. } => FrameStatus::Lost,
        }
    }
}

impl State {
    /// The initial state.
    pub fn start() -> Self {
        State::Bootstrapping(Bootstrap::first())
    }

    /// The transition on `event`, which happened on frame `frame`. Every transition of the
    /// pipeline is here.
    pub fn advance(&mut self, event: Event, frame: usize) {
        match event {
            Event::Waiting | Event::Localised => {}
            Event::NewReference { old_reference } => {
                tracing::debug!(frame, old_reference, "bootstrap: new reference frame");
            }
            Event::Initialised => {
                tracing::info!(frame, "map initialised");
                *self = State::Tracking;
            }
            Event::Lost { bootstrap, speed } => {
                tracing::warn!(
                    frame,
                    "tracking lost: too few localisation inliers; re-initialising"
                );
                *self = match speed {
                    Some(speed) => State::Reinitialising { bootstrap, speed },
                    None => State::Bootstrapping(bootstrap),
                };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_transition() {
        let mut s = State::start();
        s.advance(Event::Waiting, 1);
        assert!(matches!(s, State::Bootstrapping(_)));
        s.advance(Event::NewReference { old_reference: 0 }, 2);
        assert!(matches!(s, State::Bootstrapping(_)));
        s.advance(Event::Initialised, 3);
        assert!(matches!(s, State::Tracking));
        s.advance(Event::Localised, 4);
        assert!(matches!(s, State::Tracking));
        let lost = |speed| Event::Lost {
            bootstrap: Bootstrap::first(),
            speed,
        };
        s.advance(lost(Some(0.5)), 5);
        assert!(matches!(s, State::Reinitialising { speed, .. } if speed == 0.5));
        s.advance(Event::Waiting, 6);
        assert!(matches!(s, State::Reinitialising { .. }));
        s.advance(Event::Initialised, 7);
        assert!(matches!(s, State::Tracking));
        s.advance(lost(None), 8);
        assert!(matches!(s, State::Bootstrapping(_)));
        assert_eq!(lost(None).status(), FrameStatus::Lost);
        assert_eq!(Event::Initialised.status(), FrameStatus::Initialised);
    }
}
