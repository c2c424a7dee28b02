//! A blocking client of the protocol, for the simulator's closed loop, the tests and the
//! benchmarks: it sends one message and reads its reply.

use std::io::{self, BufRead, BufReader, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};

use serde_json::Value;

/// A connection to a server: its replies come in on `R`, messages go out on `W`.
pub struct Client<R: Read, W: Write> {
    replies: BufReader<R>,
    messages: W,
    line: String,
}

impl<R: Read, W: Write> Client<R, W> {
    pub fn new(replies: R, messages: W) -> Client<R, W> {
        Client {
            replies: BufReader::new(replies),
            messages,
            line: String::new(),
        }
    }

    /// Sends one line and reads the reply's line.
    pub fn send_line(&mut self, line: &str) -> io::Result<&str> {
        self.messages.write_all(line.as_bytes())?;
        self.messages.write_all(b"\n")?;
        self.messages.flush()?;
        self.read_line()
    }

    /// Reads a line the server sent unasked (a refusal when it is full).
    pub fn read_line(&mut self) -> io::Result<&str> {
        self.line.clear();
        if self.replies.read_line(&mut self.line)? == 0 {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "the server closed the connection",
            ));
        }
        Ok(self.line.trim_end())
    }

    /// Sends one message and reads its reply.
    pub fn send(&mut self, message: &Value) -> io::Result<Value> {
        let reply = self.send_line(&message.to_string())?;
        serde_json::from_str(reply)
            .map_err(|error| io::Error::new(io::ErrorKind::InvalidData, error))
    }
}

/// A client of a TCP server.
pub fn connect(address: impl ToSocketAddrs) -> io::Result<Client<TcpStream, TcpStream>> {
    let stream = TcpStream::connect(address)?;
    stream.set_nodelay(true)?;
    Ok(Client::new(stream.try_clone()?, stream))
}
