//! The server's two transports: standard input and output (one client, the process's
//! parent), and TCP (several clients at once, each its own session and thread, at most
//! `max_clients`). Both read lines through [`read_line`], which holds at most
//! [`MAX_MESSAGE_BYTES`] of a line: a longer one is answered with `E0707` and skipped, so a
//! client cannot make the server hold more than that.

use std::io::{self, BufRead, BufReader, BufWriter, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use crate::protocol::{ErrorReply, MAX_MESSAGE_BYTES, Reply};
use crate::session::{Service, Session};

/// One line of input.
#[derive(Debug, PartialEq)]
pub enum Line {
    Text(String),
    /// Longer than the cap; its bytes were skipped.
    TooLong,
    /// Not UTF-8.
    NotText,
}

/// The next line of `reader` (without its newline, and without a carriage return before
/// it), or `None` at the end of the input. A last line without a newline counts.
pub fn read_line(reader: &mut impl BufRead, max: usize) -> io::Result<Option<Line>> {
    let mut bytes = Vec::new();
    let mut too_long = false;
    let mut any = false;
    loop {
        let available = match reader.fill_buf() {
            Ok(available) => available,
            Err(error) if error.kind() == io::ErrorKind::Interrupted => continue,
            Err(error) => return Err(error),
        };
        if available.is_empty() {
            if !any {
                return Ok(None);
            }
            break;
        }
        any = true;
        let (chunk, used, done) = match available.iter().position(|&byte| byte == b'\n') {
            Some(end) => (&available[..end], end + 1, true),
            None => (available, available.len(), false),
        };
        if !too_long {
            if bytes.len() + chunk.len() >= max {
                too_long = true;
                bytes = Vec::new();
            } else {
                bytes.extend_from_slice(chunk);
            }
        }
        reader.consume(used);
        if done {
            break;
        }
    }
    if too_long {
        return Ok(Some(Line::TooLong));
    }
    if bytes.last() == Some(&b'\r') {
        bytes.pop();
    }
    Ok(Some(match String::from_utf8(bytes) {
        Ok(text) => Line::Text(text),
        Err(_) => Line::NotText,
    }))
}

/// The reply to one line of input.
pub fn reply_to(session: &mut Session, line: Line) -> Reply {
    match line {
        Line::Text(text) => session.handle(&text),
        Line::TooLong => Reply::Error(ErrorReply::new(
            "E0707",
            format!("the message is longer than {MAX_MESSAGE_BYTES} bytes; it was skipped"),
        )),
        Line::NotText => Reply::Error(ErrorReply::new("E0701", "the message is not UTF-8 text")),
    }
}

/// Serves one client over `input` and `output` until the input ends.
pub fn serve_stream(service: &Service, input: impl BufRead, output: impl Write) -> io::Result<()> {
    let mut input = input;
    let mut output = BufWriter::new(output);
    let mut session = Session::new(service);
    while let Some(line) = read_line(&mut input, MAX_MESSAGE_BYTES)? {
        let reply = reply_to(&mut session, line);
        output.write_all(reply.to_line().as_bytes())?;
        output.write_all(b"\n")?;
        output.flush()?;
    }
    Ok(())
}

/// Serves standard input and output (`taskc serve --stdio`).
pub fn serve_stdio(service: &Service) -> io::Result<()> {
    serve_stream(service, io::stdin().lock(), io::stdout().lock())
}

/// How the TCP server treats its clients.
#[derive(Clone, Copy, Debug)]
pub struct TcpSettings {
    /// Clients served at once; one more is told so and disconnected.
    pub max_clients: usize,
    /// A client silent for this long is disconnected, freeing its episode.
    pub idle: Duration,
}

/// Accepts clients on `listener` for ever, each in its own thread.
pub fn serve_tcp(
    service: Arc<Service>,
    listener: TcpListener,
    settings: TcpSettings,
) -> io::Result<()> {
    let active = Arc::new(AtomicUsize::new(0));
    for stream in listener.incoming() {
        // A connection that failed before it was accepted concerns that client only.
        let Ok(stream) = stream else { continue };
        if active.fetch_add(1, Ordering::SeqCst) >= settings.max_clients {
            active.fetch_sub(1, Ordering::SeqCst);
            refuse(stream, settings.max_clients);
            continue;
        }
        let client = Client {
            active: Arc::clone(&active),
        };
        let service = Arc::clone(&service);
        let spawned = std::thread::Builder::new()
            .name("taskc-serve-client".to_string())
            .spawn(move || {
                let _client = client;
                // The client's errors end its connection, not the server.
                let _ = serve_client(&service, stream, settings.idle);
            });
        if spawned.is_err() {
            // The guard moved into the closure was dropped with it.
            continue;
        }
    }
    Ok(())
}

/// One client of the TCP server, counted while it is connected.
struct Client {
    active: Arc<AtomicUsize>,
}

impl Drop for Client {
    fn drop(&mut self) {
        self.active.fetch_sub(1, Ordering::SeqCst);
    }
}

fn serve_client(service: &Service, stream: TcpStream, idle: Duration) -> io::Result<()> {
    stream.set_nodelay(true)?;
    stream.set_read_timeout(Some(idle))?;
    stream.set_write_timeout(Some(idle))?;
    let reader = BufReader::new(stream.try_clone()?);
    serve_stream(service, reader, stream)
}

/// Tells a client the server is full, and closes the connection.
fn refuse(mut stream: TcpStream, max_clients: usize) {
    let reply = Reply::Error(ErrorReply::new(
        "E0709",
        format!(
            "the server serves {max_clients} clients at once and all are connected; try again later"
        ),
    ));
    let _ = stream.set_write_timeout(Some(Duration::from_secs(1)));
    let _ = stream.write_all((reply.to_line() + "\n").as_bytes());
    // Only the sending half is closed: the client reads the refusal, then the end.
    let _ = stream.shutdown(std::net::Shutdown::Write);
}

/// Whether `address` is on this machine only.
pub fn is_loopback(address: &SocketAddr) -> bool {
    address.ip().is_loopback()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(input: &[u8], max: usize) -> Vec<Line> {
        let mut reader = io::BufReader::with_capacity(4, input);
        let mut out = Vec::new();
        while let Some(line) = read_line(&mut reader, max).expect("memory reads") {
            out.push(line);
        }
        out
    }

    #[test]
    fn lines_are_split_at_newlines_and_capped() {
        let text = |s: &str| Line::Text(s.to_string());
        assert_eq!(
            lines(b"ab\r\ncd\n\nef", 100),
            vec![text("ab"), text("cd"), text(""), text("ef")]
        );
        assert_eq!(
            lines(b"0123456789\nab\n", 8),
            vec![Line::TooLong, text("ab")]
        );
        assert_eq!(lines(b"\xff\xfe\nab", 8), vec![Line::NotText, text("ab")]);
        assert!(lines(b"", 8).is_empty());
    }
}
