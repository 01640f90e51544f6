//! Node logs that a test keeps and shows only when it fails: each node's stderr
//! goes to a file; if the test panics, dropping [`Logs`] prints every file (libtest
//! shows a failing test's output), so a failure comes with the nodes' own words.
//! Issue 19: several tests sent the nodes' logs to /dev/null.

#![allow(clippy::unwrap_used, dead_code)]

use std::path::PathBuf;
use std::process::Stdio;

pub struct Logs {
    dir: tempfile::TempDir,
    names: std::cell::RefCell<Vec<String>>,
}

impl Logs {
    pub fn new() -> Logs {
        Logs {
            dir: tempfile::tempdir().unwrap(),
            names: Default::default(),
        }
    }

    /// A `Stdio` for a child's stderr (or stdout), appending to the log `name`.
    pub fn to(&self, name: &str) -> Stdio {
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.path(name))
            .unwrap();
        let mut names = self.names.borrow_mut();
        if !names.iter().any(|n| n == name) {
            names.push(name.to_string());
        }
        Stdio::from(f)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(format!("{name}.log"))
    }

    /// Every log, each under its name.
    pub fn all(&self) -> String {
        let mut out = String::new();
        for n in self.names.borrow().iter() {
            let text = std::fs::read_to_string(self.path(n)).unwrap_or_default();
            out += &format!("----- {n} -----\n{text}\n");
        }
        out
    }
}

impl Drop for Logs {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("the nodes' logs of the failed test:\n{}", self.all());
        }
    }
}
