//! The messages of `taskc serve`, version [`PROTOCOL`]: what a client sends, what the server
//! replies, and the error codes of messages at fault. Every message gets exactly one reply
//! line, so a client can match replies to messages by order.

use std::collections::BTreeMap;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// The protocol's version, in the reply to `start` and in every error.
pub const PROTOCOL: u32 = 1;

/// The codes of the protocol's own errors, each documented in docs/errors.md.
pub const CODES: &[&str] = &[
    "E0701", "E0702", "E0703", "E0704", "E0705", "E0706", "E0707", "E0708", "E0709", "E0710",
];

/// The largest message the server reads, in bytes with its newline; a longer line is
/// answered with `E0707` and skipped.
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

/// Frames by name, each its values keyed like the frame's CSV columns without the prefix
/// (`p.x` .. `q.z` for a pose).
pub type FramesMessage = BTreeMap<String, BTreeMap<String, f64>>;

/// A message from the client.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    Start(Start),
    State(State),
    Observe(Observe),
    Takeover,
    Stop,
}

/// `start`: opens an episode.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    /// The frames read from columns; frames the task fixes are not given.
    #[serde(default)]
    pub frames: FramesMessage,
    /// The state at step 0, in the task's layout order, rates included.
    pub state: Vec<f64>,
    /// The shared secret, when the server was given `--token-file`.
    #[serde(default)]
    pub token: Option<String>,
    /// The steps to plan; default the task's horizon.
    #[serde(default)]
    pub horizon: Option<usize>,
    /// Also send each step's feedback gains in its command.
    #[serde(default)]
    pub gains: bool,
}

/// `state`: the robot's state at a step; the reply is that step's command.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct State {
    pub step: usize,
    pub state: Vec<f64>,
    /// Frames that moved (those not named keep their pose); the motion is replanned.
    #[serde(default)]
    pub frames: Option<FramesMessage>,
}

/// `observe`: an operator's step; the forward variable advances, no command is given.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observe {
    pub state: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Empty {}

/// The feedback of one step (Eq. 18): the command is
/// `stiffness (target_x - x) + damping (target_v - dx) + feedforward`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GainsReply {
    pub target: Vec<f64>,
    pub stiffness: Vec<Vec<f64>>,
    pub damping: Vec<Vec<f64>>,
    pub feedforward: Vec<f64>,
}

/// A reply of the server.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Reply {
    Started {
        protocol: u32,
        task: String,
        /// The planned horizon, in steps of `dt` seconds.
        horizon: usize,
        dt: f64,
        /// The values of a state, and of a command.
        state_dim: usize,
        command_dim: usize,
        /// Whether commands are feedback (the Riccati solver's gains) or the planned motion.
        feedback: bool,
        /// The planned state at step 0 (1-based) and the forward variable.
        state: usize,
        h: Vec<f64>,
    },
    Command {
        step: usize,
        /// The state the command leads to at step + 1, in the layout's order.
        reference: Vec<f64>,
        /// The control of Eq. 18 (accelerations), `null` without feedback gains.
        command: Option<Vec<f64>>,
        #[serde(skip_serializing_if = "Option::is_none")]
        gains: Option<GainsReply>,
        /// The planned state at this step (1-based) and the forward variable.
        state: usize,
        h: Vec<f64>,
        /// Why the motion was planned again at this step: `frames` or `resumed`.
        #[serde(skip_serializing_if = "Option::is_none")]
        replanned: Option<&'static str>,
        /// The horizon, when a replan changed it.
        #[serde(skip_serializing_if = "Option::is_none")]
        horizon: Option<usize>,
    },
    Observed {
        step: usize,
        state: usize,
        h: Vec<f64>,
    },
    Planned {
        /// The step the plan continues from: the last observed one, whose command is next.
        step: usize,
        horizon: usize,
        state: usize,
        h: Vec<f64>,
    },
    Stopped {
        steps: usize,
    },
    Error(ErrorReply),
}

/// An error reply: the episode, if any, goes on as before the message.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorReply {
    pub protocol: u32,
    pub code: &'static str,
    pub message: String,
}

impl ErrorReply {
    pub fn new(code: &'static str, message: impl Into<String>) -> ErrorReply {
        ErrorReply {
            protocol: PROTOCOL,
            code,
            message: message.into(),
        }
    }

    /// A runtime error with its own code (E04xx).
    pub fn coded(error: &dyn taskc_runtime::Coded) -> ErrorReply {
        ErrorReply::new(error.code(), error.to_string())
    }
}

impl Reply {
    /// The reply as one line of JSON, without the newline.
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).expect("a reply is plain data")
    }
}

/// The names of the message types, for the error that names none of them.
pub const TYPES: [&str; 5] = ["start", "state", "observe", "takeover", "stop"];

/// Reads one message.
pub fn parse(line: &str) -> Result<Request, ErrorReply> {
    let value: Value = serde_json::from_str(line)
        .map_err(|error| ErrorReply::new("E0701", format!("the message is not JSON: {error}")))?;
    let Value::Object(mut fields) = value else {
        return Err(ErrorReply::new(
            "E0701",
            "a message is a JSON object, such as {\"type\": \"stop\"}",
        ));
    };
    let kind = match fields.remove("type") {
        Some(Value::String(kind)) => kind,
        Some(_) => return Err(unknown_type("`type` is not a string")),
        None => return Err(unknown_type("the message has no `type`")),
    };
    match kind.as_str() {
        "start" => fields_of(fields, &kind).map(Request::Start),
        "state" => fields_of(fields, &kind).map(Request::State),
        "observe" => fields_of(fields, &kind).map(Request::Observe),
        "takeover" => fields_of::<Empty>(fields, &kind).map(|_| Request::Takeover),
        "stop" => fields_of::<Empty>(fields, &kind).map(|_| Request::Stop),
        other => Err(unknown_type(&format!("unknown type `{}`", clip(other)))),
    }
}

fn unknown_type(what: &str) -> ErrorReply {
    ErrorReply::new(
        "E0702",
        format!("{what}: a message's `type` is one of {}", TYPES.join(", ")),
    )
}

fn fields_of<T: DeserializeOwned>(fields: Map<String, Value>, kind: &str) -> Result<T, ErrorReply> {
    serde_json::from_value(Value::Object(fields))
        .map_err(|error| ErrorReply::new("E0703", format!("`{kind}`: {error}")))
}

/// At most 40 characters of a client's text, for a message that quotes it.
pub fn clip(text: &str) -> String {
    let mut clipped: String = text.chars().take(40).collect();
    if clipped.len() < text.len() {
        clipped.push_str("...");
    }
    clipped
}

#[cfg(test)]
mod tests {
    use super::*;

    fn code(line: &str) -> &'static str {
        parse(line).expect_err("an error").code
    }

    #[test]
    fn messages_parse_by_type() {
        assert_eq!(parse(r#"{"type": "stop"}"#), Ok(Request::Stop));
        assert_eq!(parse(r#"{"type": "takeover"}"#), Ok(Request::Takeover));
        let Ok(Request::State(state)) = parse(r#"{"type":"state","step":3,"state":[1,2.5]}"#)
        else {
            panic!("a state message")
        };
        assert_eq!(
            (state.step, state.state, state.frames),
            (3, vec![1.0, 2.5], None)
        );
        let Ok(Request::Start(start)) =
            parse(r#"{"type":"start","state":[0],"frames":{"goal":{"p.x":1}}}"#)
        else {
            panic!("a start message")
        };
        assert_eq!(start.frames["goal"]["p.x"], 1.0);
        assert!(!start.gains);
    }

    #[test]
    fn each_fault_has_its_code() {
        assert_eq!(code(r#"{"type": "sta"#), "E0701");
        assert_eq!(code("[1, 2]"), "E0701");
        assert_eq!(code(r#"{"type":"state","step":1,"state":[NaN]}"#), "E0701");
        assert_eq!(
            code(r#"{"type":"state","step":1,"state":[1e999]}"#),
            "E0701"
        );
        assert_eq!(code(r#"{"step": 1}"#), "E0702");
        assert_eq!(code(r#"{"type": 7}"#), "E0702");
        assert_eq!(code(r#"{"type": "go"}"#), "E0702");
        assert_eq!(code(r#"{"type": "state", "state": [1]}"#), "E0703");
        assert_eq!(
            code(r#"{"type": "state", "step": -1, "state": [1]}"#),
            "E0703"
        );
        assert_eq!(
            code(r#"{"type": "state", "step": 1, "state": [null]}"#),
            "E0703"
        );
        assert_eq!(code(r#"{"type": "stop", "now": true}"#), "E0703");
    }

    #[test]
    fn replies_are_one_line_with_their_type() {
        let line = Reply::Stopped { steps: 4 }.to_line();
        assert_eq!(line, r#"{"type":"stopped","steps":4}"#);
        let error = Reply::Error(ErrorReply::new("E0701", "x")).to_line();
        assert_eq!(
            error,
            r#"{"type":"error","protocol":1,"code":"E0701","message":"x"}"#
        );
    }

    #[test]
    fn a_long_quote_is_clipped() {
        assert_eq!(clip("short"), "short");
        assert_eq!(clip(&"é".repeat(50)).chars().count(), 43);
    }
}
