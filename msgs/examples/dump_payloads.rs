//! Writes, for a sample of every message type, its CDR payload (`NAME.cdr`) and
//! its `ros2msg` schema (`NAME.msg`) to a folder, for checking against an
//! independent implementation (`msgs/tools/check_with_rosbags.py`):
//!
//! ```sh
//! cargo run -p linematch-msgs --example dump_payloads -- /tmp/msgs-dump
//! python3 msgs/tools/check_with_rosbags.py /tmp/msgs-dump   # needs `pip install rosbags`
//! ```

#[path = "../tests/common/mod.rs"]
mod common;

use std::cell::RefCell;
use std::path::PathBuf;
use std::process::ExitCode;

use msgs::{to_cdr_payload, RosMessage};

struct Out {
    dir: PathBuf,
    errors: RefCell<Vec<String>>,
}

fn dump<M: RosMessage>(out: &Out, msg: M) {
    let stem = M::TYPE_NAME.replace('/', "__");
    let r = to_cdr_payload(&msg)
        .map_err(|e| e.to_string())
        .and_then(|payload| {
            std::fs::write(out.dir.join(format!("{stem}.cdr")), payload)
                .and_then(|()| {
                    std::fs::write(out.dir.join(format!("{stem}.msg")), M::schema_text())
                })
                .map_err(|e| format!("{}: {e}", out.dir.display()))
        });
    if let Err(e) = r {
        out.errors.borrow_mut().push(e);
    }
}

fn main() -> ExitCode {
    let Some(dir) = std::env::args().nth(1) else {
        eprintln!("usage: dump_payloads DIR");
        return ExitCode::from(2);
    };
    let out = Out {
        dir: PathBuf::from(dir),
        errors: RefCell::new(Vec::new()),
    };
    if let Err(e) = std::fs::create_dir_all(&out.dir) {
        eprintln!("error: {}: {e}", out.dir.display());
        return ExitCode::FAILURE;
    }
    for_each_sample!(dump, &out);
    let errors = out.errors.into_inner();
    if errors.is_empty() {
        println!("wrote payloads and schemas to {}", out.dir.display());
        ExitCode::SUCCESS
    } else {
        for e in errors {
            eprintln!("error: {e}");
        }
        ExitCode::FAILURE
    }
}
