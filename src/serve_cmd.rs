//! `taskc serve TASK [--model MODEL] (--stdio | --listen [ADDR:]PORT) [--token-file F]
//! [--max-clients N] [--idle-timeout SECONDS]`: the learned skill in a robot's control loop,
//! over the JSON-lines protocol of docs/serve.md.

use std::net::{SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use taskc_compiler::lower::settings::horizon_problem;
use taskc_serve::Service;
use taskc_serve::transport::{self, TcpSettings};

use crate::output::Format;
use crate::pipeline::{Failure, default_model_path, lower, read_model};

/// The arguments of `taskc serve`.
#[derive(clap::Args)]
#[command(group = clap::ArgGroup::new("transport").required(true).args(["stdio", "listen"]))]
pub struct Options {
    pub task: PathBuf,
    /// The model file; default `<task stem>.model.json` in the current folder.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Serve one client on standard input and output.
    #[arg(long)]
    pub stdio: bool,
    /// Serve TCP clients on `ADDR:PORT`, or on `PORT` of the loopback address. An address
    /// other than loopback needs --token-file.
    #[arg(long, value_name = "[ADDR:]PORT")]
    pub listen: Option<String>,
    /// A file holding the shared secret every `start` message must carry as `token`.
    #[arg(long, value_name = "FILE")]
    pub token_file: Option<PathBuf>,
    /// TCP clients served at once; one more is refused with E0709.
    #[arg(long, value_name = "N", default_value_t = 16)]
    pub max_clients: usize,
    /// Disconnect a TCP client silent for this many seconds, freeing its episode.
    #[arg(long, value_name = "SECONDS", default_value_t = 30.0)]
    pub idle_timeout: f64,
}

pub fn run(options: &Options) -> Result<(), Failure> {
    let address = match &options.listen {
        Some(text) => Some(listen_address(text)?),
        None => None,
    };
    if let Some(address) = &address
        && !transport::is_loopback(address)
        && options.token_file.is_none()
    {
        return Err(format!("--listen {address} accepts clients from other machines: give --token-file FILE with a shared secret, or listen on 127.0.0.1").into());
    }
    if options.max_clients == 0 {
        return Err("--max-clients must be at least 1".to_string().into());
    }
    if !(options.idle_timeout.is_finite()
        && options.idle_timeout > 0.0
        && options.idle_timeout <= 86_400.0)
    {
        return Err(
            "--idle-timeout is a number of seconds above 0 and at most 86400"
                .to_string()
                .into(),
        );
    }
    let compiled = lower(&options.task, Format::Text)?;
    let lowered = &compiled.lowered;
    let program = lowered.program.clone();
    let model_path = options
        .model
        .clone()
        .unwrap_or_else(|| default_model_path(&options.task));
    let skill = read_model(&model_path, lowered)?;
    let longest = lowered
        .demonstrations
        .values()
        .map(|demo| demo.trajectory.ncols())
        .max()
        .unwrap_or(0);
    let (solver, n, dt) = (
        program.controller.solver,
        program.spec.layout.value_dim(),
        program.spec.dt,
    );
    let check =
        Box::new(
            move |horizon: usize| match horizon_problem(horizon, solver, n, longest, dt) {
                None => Ok(()),
                Some(problem) => Err(format!("{horizon} steps: {}", problem.message())),
            },
        );
    let mut service = Service::new(program, skill.model, check);
    if let Some(path) = &options.token_file {
        service = service.with_token(&read_token(path)?);
    }
    match address {
        None => transport::serve_stdio(&service)
            .map_err(|error| format!("standard input or output failed: {error}").into()),
        Some(address) => {
            let listener = TcpListener::bind(address)
                .map_err(|error| format!("--listen {address}: cannot listen there: {error}"))?;
            let bound = listener.local_addr().unwrap_or(address);
            eprintln!("taskc serve: listening on {bound}");
            let settings = TcpSettings {
                max_clients: options.max_clients,
                idle: Duration::from_secs_f64(options.idle_timeout),
            };
            transport::serve_tcp(Arc::new(service), listener, settings)
                .map_err(|error| format!("serving {bound} failed: {error}").into())
        }
    }
}

/// `ADDR:PORT`, or a port alone on the loopback address.
fn listen_address(text: &str) -> Result<SocketAddr, Failure> {
    if let Ok(port) = text.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    text.parse::<SocketAddr>().map_err(|_| {
        format!("--listen {text}: give ADDR:PORT (127.0.0.1:7000, [::1]:7000) or a port").into()
    })
}

/// The shared secret: the file's text without the spaces and newlines around it.
fn read_token(path: &std::path::Path) -> Result<String, Failure> {
    let text = taskc_runtime::input::read_text(path, 4096)
        .map_err(|error| format!("--token-file {}: {error}", path.display()))?;
    let token = text.trim();
    if token.is_empty() {
        return Err(format!("--token-file {}: the file holds no token", path.display()).into());
    }
    Ok(token.to_string())
}
