#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The results database behind `linematch inspect --db` and `linematch spc`:
//! SQLite by default (DIR/../results.sqlite), a real PostgreSQL server that
//! this test starts itself (Debian's postgresql: initdb + pg_ctl as the
//! `postgres` user when run as root, in a temp folder it owns, on a free
//! local port, socket in that folder; stopped at the end), and the failures:
//! an unreachable server, a locked SQLite file, a path that cannot be a
//! SQLite file. On every failure the verdict and report are on disk and the
//! command exits 2 naming the cause.
//!
//! The scans are synthetic (inspect::synthetic, 1 mm grid), the answers known
//! by construction: nominal passes at ±0.1 mm, a 0.5 mm dent fails.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use inspect::defect::SimDefect;
use inspect::synthetic::{ortho_scan, stepped_block};
use nalgebra::{Isometry3, Point3, Vector3};
use scan::io::{write_mesh, MeshFormat};
use scan::scene::Mesh;

fn linematch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(args)
        .output()
        .unwrap()
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The CAD (mm STL) and three scans: nominal, a 0.5 mm and a 0.3 mm dent.
fn parts(dir: &Path) -> (PathBuf, Vec<PathBuf>) {
    let part = stepped_block(0.06, 0.04, 0.03, 0.015);
    let cad = dir.join("part.stl");
    let mm = Mesh {
        vertices_m: part
            .vertices_m
            .iter()
            .map(|p| Point3::from(p.coords * 1e3))
            .collect(),
        ..part.clone()
    };
    write_mesh(&cad, &mm, MeshFormat::Stl).unwrap();
    let pose = Isometry3::new(Vector3::new(0.02, -0.01, 0.7), Vector3::new(0.2, 2.5, -0.4));
    let mut scans = Vec::new();
    for (name, depth) in [("p1", 0.0), ("p2", 0.5), ("p3", 0.3)] {
        let m = if depth > 0.0 {
            SimDefect::parse(&format!(
                "dent:centre=0.012,0.022,0.03,radius_mm=8,depth_mm={depth}"
            ))
            .unwrap()
            .apply(&part)
        } else {
            part.clone()
        };
        let s = ortho_scan(&m, Vector3::new(0.3, 0.4, -1.0), 0.001);
        let p = dir.join(format!("{name}.ply"));
        write_mesh(&p, &s.transformed(&pose), MeshFormat::PlyBinary).unwrap();
        scans.push(p);
    }
    (cad, scans)
}

fn inspect(scan: &Path, cad: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut a = vec![
        "inspect",
        "--scan",
        scan.to_str().unwrap(),
        "--reference",
        cad.to_str().unwrap(),
        "--reference-scale",
        "0.001",
        "--tolerance",
        "0.1",
        "--run",
        "shift-1",
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend(extra);
    linematch(&a)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Inspects the three parts into `db` (None: the default), then runs SPC on
/// max_mm; checks the figures against the inspections' own values.
fn three_parts_then_spc(t: &Path, db: Option<&str>, db_for_spc: &str) {
    let (cad, scans) = parts(t);
    let mut max_mm = Vec::new();
    for (i, s) in scans.iter().enumerate() {
        let out = t.join("inspections").join(format!("i{i}"));
        let extra: Vec<&str> = db.map(|d| vec!["--db", d]).unwrap_or_default();
        let o = inspect(s, &cad, &out, &extra);
        assert!(o.status.success(), "{}", err(&o));
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(stdout.contains(&format!("as #{}", i + 1)), "{stdout}");
        let j = json(&out.join("inspection.json"));
        max_mm.push(j["deviation"]["max_mm"].as_f64().unwrap());
        assert_eq!(j["verdict"], if i == 0 { "pass" } else { "fail" });
    }
    let spc = t.join("spc");
    let o = linematch(&[
        "spc",
        "--db",
        db_for_spc,
        "--feature",
        "max_mm",
        "--feature",
        "p95_abs_mm",
        "--run",
        "shift-1",
        "--out",
        spc.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", err(&o));
    let j = json(&spc.join("spc.json"));
    let f = j["features"].as_array().unwrap();
    assert_eq!(f.len(), 2);
    let m = f.iter().find(|x| x["name"] == "max_mm").unwrap();
    assert_eq!(m["n"], 3);
    let mean = max_mm.iter().sum::<f64>() / 3.0;
    assert!((m["mean"].as_f64().unwrap() - mean).abs() < 1e-9, "{m}");
    // One pass in three.
    assert!((m["yield_share"].as_f64().unwrap() - 1.0 / 3.0).abs() < 1e-12);
    assert_eq!(
        (m["lsl"].as_f64(), m["usl"].as_f64()),
        (Some(-0.1), Some(0.1))
    );
    let img = image::open(spc.join("chart_max_mm.png")).unwrap();
    assert_eq!((img.width(), img.height()), (1000, 620));
    assert!(std::fs::read_to_string(spc.join("spc.csv"))
        .unwrap()
        .starts_with("feature,unit,n,mean"));
    // Another run: nothing selected, a clear error.
    let o = linematch(&[
        "spc",
        "--db",
        db_for_spc,
        "--run",
        "shift-2",
        "--out",
        t.join("spc2").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("no inspected part"), "{}", err(&o));
}

#[test]
fn sqlite_by_default_beside_the_output_folder_and_spc_over_it() {
    let t = tempfile::tempdir().unwrap();
    let db = t.path().join("inspections/results.sqlite");
    three_parts_then_spc(t.path(), None, db.to_str().unwrap());
    let c = rusqlite::Connection::open(&db).unwrap();
    let v: i64 = c
        .query_row("SELECT MAX(version) FROM schema_migrations", [], |r| {
            r.get(0)
        })
        .unwrap();
    assert_eq!(v, results::schema::LATEST);
    let files: i64 = c
        .query_row(
            "SELECT COUNT(*) FROM files WHERE name = 'report.html'",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(files, 3);
}

#[test]
fn a_locked_or_impossible_sqlite_file_is_reported_after_the_files_are_written() {
    let t = tempfile::tempdir().unwrap();
    let (cad, scans) = parts(t.path());
    let db = t.path().join("locked.sqlite");
    results::Store::open(db.to_str().unwrap()).unwrap();
    let holder = rusqlite::Connection::open(&db).unwrap();
    holder.execute_batch("BEGIN EXCLUSIVE").unwrap();
    let cases: [(&str, String, &str); 3] = [
        (
            "locked",
            db.display().to_string(),
            "locked by another writer",
        ),
        ("folder", t.path().display().to_string(), "is a folder"),
        (
            "nofolder",
            t.path()
                .join("no/such/folder/r.sqlite")
                .display()
                .to_string(),
            "does its folder exist",
        ),
    ];
    for (name, url, cause) in cases {
        let out = t.path().join(name);
        let o = inspect(&scans[1], &cad, &out, &["--db", &url]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", err(&o));
        assert!(err(&o).contains(cause), "{name}: {}", err(&o));
        assert!(
            err(&o).contains("the verdict and report were written"),
            "{}",
            err(&o)
        );
        assert!(String::from_utf8_lossy(&o.stdout).starts_with("FAIL: "));
        assert_eq!(json(&out.join("inspection.json"))["verdict"], "fail");
        assert!(out.join("report.html").is_file());
    }
    holder.execute_batch("ROLLBACK").unwrap();
}

#[test]
fn an_unreachable_postgres_server_is_reported_after_the_files_are_written() {
    let t = tempfile::tempdir().unwrap();
    let (cad, scans) = parts(t.path());
    // A port nothing listens on: bound, then released.
    let port = free_port();
    let url = format!("postgres://qc:secret@127.0.0.1:{port}/qc?connect_timeout=5");
    let out = t.path().join("i");
    let o = inspect(&scans[0], &cad, &out, &["--db", &url]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(
        err(&o).contains("connecting (is the server up and reachable?)"),
        "{}",
        err(&o)
    );
    assert!(
        !err(&o).contains("secret"),
        "the password is masked: {}",
        err(&o)
    );
    assert!(out.join("report.html").is_file());
    assert_eq!(json(&out.join("inspection.json"))["verdict"], "pass");
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A PostgreSQL server in a temp folder, stopped on drop.
struct Server {
    bin: PathBuf,
    data: PathBuf,
    as_postgres: bool,
    port: u16,
    _dir: tempfile::TempDir,
}

fn pg_bin() -> PathBuf {
    let mut v: Vec<PathBuf> = std::fs::read_dir("/usr/lib/postgresql")
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path().join("bin")))
                .collect()
        })
        .unwrap_or_default();
    v.retain(|p| p.join("initdb").is_file());
    v.sort();
    v.pop().unwrap_or_else(|| {
        panic!("PostgreSQL is required for this test: apt-get install -y postgresql (.ci/run installs it)")
    })
}

impl Server {
    fn cmd(&self, tool: &str) -> Command {
        let mut c;
        if self.as_postgres {
            c = Command::new("runuser");
            c.args(["-u", "postgres", "--"]).arg(self.bin.join(tool));
        } else {
            c = Command::new(self.bin.join(tool));
        }
        c
    }

    fn start() -> Server {
        let dir = tempfile::tempdir().unwrap();
        // PostgreSQL refuses to run as root: as root, the `postgres` user owns the folder.
        let as_postgres = unsafe { libc::geteuid() } == 0;
        if as_postgres {
            let o = Command::new("chown")
                .args(["-R", "postgres:postgres"])
                .arg(dir.path())
                .output()
                .unwrap();
            assert!(o.status.success(), "chown: {}", err(&o));
        }
        let s = Server {
            bin: pg_bin(),
            data: dir.path().join("data"),
            as_postgres,
            port: free_port(),
            _dir: dir,
        };
        let o = s
            .cmd("initdb")
            .args(["-U", "postgres", "--auth=trust", "-E", "UTF8", "-D"])
            .arg(&s.data)
            .output()
            .unwrap();
        assert!(o.status.success(), "initdb: {}", err(&o));
        let sock = s._dir.path().display().to_string();
        let o = s
            .cmd("pg_ctl")
            .arg("-D")
            .arg(&s.data)
            .arg("-l")
            .arg(s._dir.path().join("log"))
            .arg("-o")
            .arg(format!("-p {} -k {sock} -h 127.0.0.1", s.port))
            .args(["-w", "-t", "60", "start"])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "pg_ctl start: {} {}",
            err(&o),
            std::fs::read_to_string(s._dir.path().join("log")).unwrap_or_default()
        );
        s
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self
            .cmd("pg_ctl")
            .arg("-D")
            .arg(&self.data)
            .args(["-m", "fast", "-w", "stop"])
            .output();
    }
}

#[test]
fn postgres_on_a_real_server_same_schema_and_spc() {
    let server = Server::start();
    let url = format!("postgres://postgres@127.0.0.1:{}/postgres", server.port);
    let t = tempfile::tempdir().unwrap();
    three_parts_then_spc(t.path(), Some(&url), &url);
    // Migrated once: reopening finds version LATEST and the three parts.
    let mut s = results::Store::open(&url).unwrap();
    assert_eq!(s.schema_version().unwrap(), results::schema::LATEST);
    assert_eq!(s.count_parts().unwrap(), 3);
    assert!(
        !t.path().join("inspections/results.sqlite").exists(),
        "nothing went to SQLite"
    );
}
