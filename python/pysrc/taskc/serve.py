"""A client of ``taskc serve`` (docs/serve.md): JSON lines over TCP or a process's pipes,
one reply per message.

    client = ServeClient.connect("127.0.0.1", 7000)
    client.start(frames, state)            # frames by name, keyed like their CSV columns
    reply = client.state(0, state)         # reply["command"], reply["reference"]

A reply of type ``error`` raises :class:`ServeError` with its code (E07xx, or the
runtime's E04xx); the episode goes on.
"""

import json
import socket
import subprocess


class ServeError(Exception):
    """An error reply of the server: ``code`` is documented in docs/errors.md."""

    def __init__(self, code, message):
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


class ServeClient:
    """A connection to ``taskc serve``: messages go to ``writer``, replies come from ``reader``."""

    def __init__(self, reader, writer, closer=None):
        self._reader = reader
        self._writer = writer
        self._closer = closer

    @classmethod
    def connect(cls, host, port, timeout=5.0):
        """A client of ``taskc serve --listen``."""
        sock = socket.create_connection((host, port), timeout=timeout)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        stream = sock.makefile("rw", encoding="utf-8", newline="\n")
        return cls(stream, stream, lambda: (stream.close(), sock.close()))

    @classmethod
    def spawn(cls, task, model, taskc="taskc"):
        """``taskc serve TASK --model MODEL --stdio`` as a child process."""
        process = subprocess.Popen(
            [taskc, "serve", str(task), "--model", str(model), "--stdio"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )

        def close():
            process.stdin.close()
            process.wait(timeout=10)

        return cls(process.stdout, process.stdin, close)

    def send(self, message):
        """Sends one message (a dict) and returns its reply (a dict)."""
        self._writer.write(json.dumps(message) + "\n")
        self._writer.flush()
        line = self._reader.readline()
        if not line:
            raise ConnectionError("the server closed the connection")
        reply = json.loads(line)
        if reply.get("type") == "error":
            raise ServeError(reply["code"], reply["message"])
        return reply

    def start(self, frames, state, **options):
        """Opens an episode; ``options`` are ``horizon``, ``gains`` and ``token``."""
        return self.send({"type": "start", "frames": frames, "state": list(state), **options})

    def state(self, step, state, frames=None):
        """The command of ``step`` for the robot's ``state``; ``frames`` that moved replan."""
        message = {"type": "state", "step": step, "state": list(state)}
        if frames is not None:
            message["frames"] = frames
        return self.send(message)

    def observe(self, state):
        """An operator's step: the forward variable advances, no command."""
        return self.send({"type": "observe", "state": list(state)})

    def takeover(self):
        """Plans the rest from the motion observed so far."""
        return self.send({"type": "takeover"})

    def stop(self):
        return self.send({"type": "stop"})

    def close(self):
        if self._closer is not None:
            self._closer()
            self._closer = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
