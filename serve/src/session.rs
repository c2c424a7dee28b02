//! A client's session: its messages in order, each answered by one reply, and the episode
//! they open. A message at fault is answered with an error and changes nothing, so the
//! episode goes on with the next valid message.

use subtle::ConstantTimeEq;
use taskc_runtime::plan::Program;
use taskc_runtime::skill::Learned;

use crate::episode::Episode;
use crate::protocol::{self, ErrorReply, Reply, Request};

/// Whether a horizon can be planned: the checks `taskc run` applies to its own.
pub type HorizonCheck = Box<dyn Fn(usize) -> Result<(), String> + Send + Sync>;

/// The skill being served: the task's program and the learned model, and who may use it.
pub struct Service {
    pub program: Program,
    pub model: Learned,
    /// The shared secret every `start` must carry, when one is set.
    token: Option<Vec<u8>>,
    horizon_check: HorizonCheck,
}

impl Service {
    pub fn new(program: Program, model: Learned, horizon_check: HorizonCheck) -> Service {
        Service {
            program,
            model,
            token: None,
            horizon_check,
        }
    }

    /// Every episode must be opened with `token`.
    pub fn with_token(mut self, token: &str) -> Service {
        self.token = Some(token.as_bytes().to_vec());
        self
    }

    pub fn check_horizon(&self, horizon: usize) -> Result<(), String> {
        (self.horizon_check)(horizon)
    }

    /// The token matches, compared in constant time so that a client cannot learn it from
    /// how long a refusal takes.
    fn admits(&self, token: Option<&str>) -> bool {
        match (&self.token, token) {
            (None, _) => true,
            (Some(_), None) => false,
            (Some(expected), Some(given)) => {
                bool::from(expected.as_slice().ct_eq(given.as_bytes()))
            }
        }
    }
}

/// One client's messages and its episode.
pub struct Session<'a> {
    service: &'a Service,
    episode: Option<Episode<'a>>,
}

impl<'a> Session<'a> {
    pub fn new(service: &'a Service) -> Session<'a> {
        Session {
            service,
            episode: None,
        }
    }

    /// Whether an episode is open.
    pub fn in_episode(&self) -> bool {
        self.episode.is_some()
    }

    /// The reply to one line (without its newline).
    pub fn handle(&mut self, line: &str) -> Reply {
        let reply = protocol::parse(line).and_then(|request| self.handle_request(request));
        reply.unwrap_or_else(Reply::Error)
    }

    fn handle_request(&mut self, request: Request) -> Result<Reply, ErrorReply> {
        match request {
            Request::Start(start) => {
                if !self.service.admits(start.token.as_deref()) {
                    return Err(ErrorReply::new(
                        "E0708",
                        "`start` needs the server's token: send it as \"token\"",
                    ));
                }
                // A new start ends the episode open before, as a robot that restarts would.
                let (episode, reply) = Episode::start(self.service, start)?;
                self.episode = Some(episode);
                Ok(reply)
            }
            Request::State(state) => self.episode()?.state(state),
            Request::Observe(observe) => self.episode()?.observe(observe),
            Request::Takeover => self.episode()?.takeover(),
            Request::Stop => {
                let steps = self.episode()?.steps();
                self.episode = None;
                Ok(Reply::Stopped { steps })
            }
        }
    }

    fn episode(&mut self) -> Result<&mut Episode<'a>, ErrorReply> {
        self.episode.as_mut().ok_or_else(|| {
            ErrorReply::new(
                "E0704",
                "no episode is open: send `start` with the frames and the state first",
            )
        })
    }
}
