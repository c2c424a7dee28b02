//! Long calls run on a worker thread while the caller waits with the interpreter released,
//! checking for Ctrl-C: an interrupt raises KeyboardInterrupt at once, and the abandoned
//! work finishes in the background and is dropped.
//!
//! Workers are kept for the next call: a fresh thread per call cost 0.1-0.4 ms. Even a kept
//! one costs 0.1-0.3 ms of hand-off on this 2-core machine (two wake-ups, the work's data
//! in the other core's cache), more than half of a reproduction of the valve; so a call
//! whose work is bounded to a few milliseconds runs on the caller's thread instead
//! ([`released`]), and a Ctrl-C during it is seen as soon as it returns.

use std::sync::mpsc::{self, Sender};
use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

use pyo3::prelude::*;

type Job = Box<dyn FnOnce() + Send>;

/// At most this many idle workers wait; one more that finishes exits.
const MAX_IDLE: usize = 4;

/// The idle workers, each reached by the sender of its queue, and the process they were
/// started in: after `os.fork()` the child has none of the parent's threads, so a sender
/// kept from the parent would queue work no thread ever runs.
struct Idle {
    process: u32,
    workers: Vec<Sender<Job>>,
}

static IDLE: Mutex<Idle> = Mutex::new(Idle {
    process: 0,
    workers: Vec::new(),
});

fn idle() -> MutexGuard<'static, Idle> {
    let mut idle = IDLE.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let process = std::process::id();
    if idle.process != process {
        // Forgotten, not dropped: the parent's channels are not this process's to close.
        std::mem::forget(std::mem::take(&mut idle.workers));
        idle.process = process;
    }
    idle
}

/// Runs `job` on an idle worker, or on a new one when none is idle.
fn dispatch(job: Job) {
    let mut job = job;
    while let Some(worker) = idle().workers.pop() {
        match worker.send(job) {
            Ok(()) => return,
            // The worker is gone (it cannot be, but a lost job would hang the caller).
            Err(mpsc::SendError(returned)) => job = returned,
        }
    }
    std::thread::spawn(move || {
        let (sender, receiver) = mpsc::channel::<Job>();
        let mut job = job;
        loop {
            job();
            {
                let mut idle = idle();
                if idle.workers.len() >= MAX_IDLE {
                    return;
                }
                idle.workers.push(sender.clone());
            }
            match receiver.recv() {
                Ok(next) => job = next,
                Err(_) => return,
            }
        }
    });
}

/// Runs `work` on a worker with the interpreter released, checking for Ctrl-C every 50 ms:
/// an interrupt raises KeyboardInterrupt at once (the work finishes in the background and
/// is dropped).
pub fn interruptible<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce() -> T + Send + 'static,
) -> PyResult<T> {
    let (sender, receiver) = mpsc::channel();
    dispatch(Box::new(move || {
        let _ = sender.send(work());
    }));
    // `detach` runs its closure without the interpreter, so what it borrows must be
    // shareable: a receiver is only sendable, hence the lock (never contended).
    let receiver = Mutex::new(receiver);
    loop {
        let waited = py.detach(|| {
            let receiver = receiver
                .lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner());
            receiver.recv_timeout(Duration::from_millis(50))
        });
        match waited {
            Ok(value) => return Ok(value),
            Err(mpsc::RecvTimeoutError::Timeout) => py.check_signals()?,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(pyo3::exceptions::PyRuntimeError::new_err(
                    "taskc's worker thread stopped without a result (a bug: please report it)",
                ));
            }
        }
    }
}

/// Runs `work` on the caller's thread with the interpreter released: for work bounded to a
/// few milliseconds, which a Ctrl-C interrupts as soon as it returns.
pub fn released<T: Send>(py: Python<'_>, work: impl FnOnce() -> T + Send) -> T {
    py.detach(work)
}
