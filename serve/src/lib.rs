//! `taskc serve`: a learned skill in a robot's control loop. A client opens an episode with
//! the frames and its state, then reports its state at every step and gets the next command
//! back; an operator may drive first (`observe`) and hand over (`takeover`); frames that
//! move replan from the current state. The protocol is JSON lines, one reply per message;
//! docs/serve.md describes it and docs/errors.md its error codes (E07xx, and the runtime's
//! own for a state or plan at fault).
//!
//! The crate knows the runtime's programs and models, not task files: `taskc serve` compiles
//! the task and reads the model, then hands both to a [`Service`].

pub mod client;
mod episode;
mod frames;
pub mod protocol;
mod session;
pub mod transport;

pub use episode::Episode;
pub use protocol::{ErrorReply, PROTOCOL};
pub use session::{Service, Session};
