//! A real terminal for the REPL's tests: a private tmux server (its own socket, so tests
//! running side by side never share one) with one session on a command, its screen read
//! back with the scrollback, keys sent as a person types them. The server is killed when
//! the [`Tmux`] is dropped, a failed test included.
#![allow(dead_code, clippy::expect_used, clippy::unwrap_used)]

use std::process::{Command, Output};
use std::time::Duration;

pub struct Tmux {
    socket: String,
}

impl Tmux {
    /// `command` (a shell line) in a `width` × `height` terminal on a server of its own,
    /// named after `name` and this process; `None` when tmux is not installed (the caller
    /// skips, saying so).
    pub fn start(name: &str, width: u16, height: u16, command: &str) -> Option<Tmux> {
        if Command::new("tmux").arg("-V").output().is_err() {
            eprintln!("skipped: tmux is not installed");
            return None;
        }
        let tmux = Tmux {
            socket: format!("{name}-{}", std::process::id()),
        };
        let (w, h) = (width.to_string(), height.to_string());
        let started = tmux.run(&["new-session", "-d", "-x", &w, "-y", &h, "-s", "t", command]);
        assert!(started.status.success(), "{}", String::from_utf8_lossy(&started.stderr));
        Some(tmux)
    }

    fn run(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .args(["-L", &self.socket])
            .args(args)
            .output()
            .expect("tmux")
    }

    /// Everything the terminal has shown, the scrollback included.
    pub fn screen(&self) -> String {
        String::from_utf8_lossy(&self.run(&["capture-pane", "-p", "-S", "-", "-t", "t"]).stdout).into_owned()
    }

    /// Wait (up to a minute) until `what` has appeared `count` times; panics with the
    /// screen otherwise.
    pub fn wait_for(&self, what: &str, count: usize) {
        for _ in 0..600 {
            if self.screen().matches(what).count() >= count {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        panic!("`{what}` (×{count}) never appeared:\n{}", self.screen());
    }

    /// Keys as tmux's `send-keys` names them (`"Enter"`, `"Tab"`, `"C-c"`, or text).
    pub fn keys(&self, keys: &[&str]) {
        self.run(&[&["send-keys", "-t", "t"][..], keys].concat());
    }

    /// Type `text`, press Enter, and wait until `then` has appeared `count` times.
    pub fn line(&self, text: &str, then: &str, count: usize) {
        self.keys(&[text, "Enter"]);
        self.wait_for(then, count);
    }

    /// `quit` the REPL and give it a moment to save its history before the server goes.
    pub fn quit(&self) {
        self.keys(&["quit", "Enter"]);
        std::thread::sleep(Duration::from_millis(300));
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        self.run(&["kill-server"]);
    }
}
