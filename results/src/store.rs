//! The results store: an embedded SQLite file by default, or a PostgreSQL
//! server for a plant where many cells report to one database. Both are
//! opened from one string ([`Store::open`]), migrated on open (see
//! [`crate::schema`]) and written one part per transaction.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::record::PartRecord;
use crate::schema::{self, sql, Dialect};
use crate::{Error, Result};

/// A writer that holds the SQLite file longer than this makes the insert fail
/// as locked (a cell waits this long, then reports and goes on).
pub const SQLITE_BUSY_TIMEOUT: Duration = Duration::from_secs(5);

/// A PostgreSQL server that does not answer within this is unreachable
/// (unless the URL sets `connect_timeout`).
pub const POSTGRES_CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

/// Where the results go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    Sqlite(PathBuf),
    /// The URL as given (it may hold a password: print [`mask_url`] of it).
    Postgres(String),
}

impl Location {
    /// `postgres://…` or `postgresql://…` → PostgreSQL; `sqlite:PATH`,
    /// `sqlite://PATH` or a plain path → SQLite; another `scheme://` is an error.
    ///
    /// ```
    /// use results::store::Location;
    /// assert_eq!(Location::parse("a/results.sqlite").unwrap(), Location::Sqlite("a/results.sqlite".into()));
    /// assert_eq!(Location::parse("sqlite:///tmp/r.db").unwrap(), Location::Sqlite("/tmp/r.db".into()));
    /// assert!(matches!(Location::parse("postgresql://u@h/db").unwrap(), Location::Postgres(_)));
    /// assert!(Location::parse("mysql://h/db").is_err());
    /// ```
    pub fn parse(s: &str) -> Result<Location> {
        if s.starts_with("postgres://") || s.starts_with("postgresql://") {
            return Ok(Location::Postgres(s.to_string()));
        }
        let path = s
            .strip_prefix("sqlite://")
            .or_else(|| s.strip_prefix("sqlite:"))
            .unwrap_or(s);
        if path.is_empty() {
            return Err(Error::invalid("database", "empty path"));
        }
        if let Some((scheme, _)) = path.split_once("://") {
            return Err(Error::invalid(
                "database",
                format!(
                    "`{scheme}://` is not supported: give a SQLite file path or a postgres:// URL"
                ),
            ));
        }
        Ok(Location::Sqlite(PathBuf::from(path)))
    }

    /// For messages: the path, or the URL with its password masked.
    pub fn display(&self) -> String {
        match self {
            Location::Sqlite(p) => p.display().to_string(),
            Location::Postgres(u) => mask_url(u),
        }
    }
}

/// The URL with the password of its user info replaced by `***`.
///
/// ```
/// assert_eq!(results::store::mask_url("postgres://qc:secret@db:5432/x"), "postgres://qc:***@db:5432/x");
/// assert_eq!(results::store::mask_url("postgres://db/x"), "postgres://db/x");
/// ```
pub fn mask_url(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    let (auth, host) = match rest.rsplit_once('@') {
        Some(x) => x,
        None => return url.to_string(),
    };
    match auth.split_once(':') {
        Some((user, _)) => format!("{scheme}://{user}:***@{host}"),
        None => url.to_string(),
    }
}

/// A parameter value of a statement (typed, for PostgreSQL's checks).
#[derive(Clone, Debug, PartialEq)]
enum Value {
    Text(Option<String>),
    Real(Option<f64>),
    Int(i64),
}

impl rusqlite::ToSql for Value {
    fn to_sql(&self) -> rusqlite::Result<rusqlite::types::ToSqlOutput<'_>> {
        match self {
            Value::Text(t) => t.to_sql(),
            Value::Real(r) => r.to_sql(),
            Value::Int(i) => i.to_sql(),
        }
    }
}

fn pg_params(v: &[Value]) -> Vec<Box<dyn postgres::types::ToSql + Sync>> {
    v.iter()
        .map(|x| -> Box<dyn postgres::types::ToSql + Sync> {
            match x {
                Value::Text(t) => Box::new(t.clone()),
                Value::Real(r) => Box::new(*r),
                Value::Int(i) => Box::new(*i),
            }
        })
        .collect()
}

fn text(s: &str) -> Value {
    Value::Text(Some(s.to_string()))
}

/// One feature value of one part, as SPC reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureRow {
    pub part_id: i64,
    pub scan_id: String,
    pub run_id: String,
    pub inspected_at: String,
    pub inspected_unix_s: f64,
    pub verdict: String,
    pub name: String,
    pub value: f64,
    pub unit: String,
    pub lsl: Option<f64>,
    pub usl: Option<f64>,
}

/// Which rows SPC reads.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Filter {
    pub feature: Option<String>,
    /// Unix seconds, inclusive.
    pub since_unix_s: Option<f64>,
    /// Unix seconds, exclusive.
    pub until_unix_s: Option<f64>,
    pub run_id: Option<String>,
}

enum Conn {
    Sqlite(rusqlite::Connection),
    Postgres(Box<postgres::Client>),
}

/// An open, migrated results database.
pub struct Store {
    conn: Conn,
    location: Location,
}

const INSERT_PART: &str = "INSERT INTO parts (scan_id, run_id, inspected_at, inspected_unix_s, verdict, reason, \
     reference, scan_path, report_dir, inspection_json) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id";
const INSERT_FEATURE: &str =
    "INSERT INTO features (part_id, name, value, unit, lsl, usl) VALUES (?, ?, ?, ?, ?, ?)";
const INSERT_DEFECT: &str =
    "INSERT INTO defects (part_id, idx, decision, sign, centre_x_m, centre_y_m, centre_z_m, \
     peak_mm, area_mm2, region) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)";
const INSERT_FILE: &str = "INSERT INTO files (part_id, name, path) VALUES (?, ?, ?)";

fn part_values(r: &PartRecord) -> Vec<Value> {
    let t = r.inspected_at;
    vec![
        text(&r.scan_id),
        text(&r.run_id),
        text(&t.to_rfc3339_opts(chrono::SecondsFormat::Millis, true)),
        Value::Real(Some(t.timestamp_millis() as f64 * 1e-3)),
        text(&r.verdict),
        text(&r.reason),
        text(&r.reference),
        text(&r.scan_path),
        text(&r.report_dir),
        text(&r.inspection_json),
    ]
}

/// The child rows of a part: (statement, values) each.
fn child_rows(id: i64, r: &PartRecord) -> Vec<(&'static str, Vec<Value>)> {
    let mut v = Vec::new();
    for f in &r.features {
        v.push((
            INSERT_FEATURE,
            vec![
                Value::Int(id),
                text(&f.name),
                Value::Real(Some(f.value)),
                text(&f.unit),
                Value::Real(f.lsl),
                Value::Real(f.usl),
            ],
        ));
    }
    for (k, d) in r.defects.iter().enumerate() {
        let c = d.centre_reference_m;
        v.push((
            INSERT_DEFECT,
            vec![
                Value::Int(id),
                Value::Int(k as i64),
                text(&d.decision),
                Value::Int(d.sign),
                Value::Real(Some(c[0])),
                Value::Real(Some(c[1])),
                Value::Real(Some(c[2])),
                Value::Real(Some(d.peak_mm)),
                Value::Real(Some(d.area_mm2)),
                Value::Text(d.region.clone()),
            ],
        ));
    }
    for (n, p) in &r.files {
        v.push((INSERT_FILE, vec![Value::Int(id), text(n), text(p)]));
    }
    v
}

fn select(filter: &Filter) -> (String, Vec<Value>) {
    let mut q = String::from(
        "SELECT p.id, p.scan_id, p.run_id, p.inspected_at, p.inspected_unix_s, p.verdict, \
         f.name, f.value, f.unit, f.lsl, f.usl FROM features f JOIN parts p ON p.id = f.part_id WHERE 1 = 1",
    );
    let mut v = Vec::new();
    if let Some(n) = &filter.feature {
        q += " AND f.name = ?";
        v.push(text(n));
    }
    if let Some(t) = filter.since_unix_s {
        q += " AND p.inspected_unix_s >= ?";
        v.push(Value::Real(Some(t)));
    }
    if let Some(t) = filter.until_unix_s {
        q += " AND p.inspected_unix_s < ?";
        v.push(Value::Real(Some(t)));
    }
    if let Some(r) = &filter.run_id {
        q += " AND p.run_id = ?";
        v.push(text(r));
    }
    q += " ORDER BY f.name, p.inspected_unix_s, p.id";
    (q, v)
}

fn now_text() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
}

impl Store {
    /// Opens (creating a SQLite file if needed) and migrates to [`schema::LATEST`].
    pub fn open(location: &str) -> Result<Store> {
        let location = Location::parse(location)?;
        let conn = match &location {
            Location::Sqlite(p) => Conn::Sqlite(open_sqlite(p)?),
            Location::Postgres(u) => Conn::Postgres(Box::new(open_postgres(u)?)),
        };
        let mut s = Store { conn, location };
        s.migrate()?;
        Ok(s)
    }

    pub fn location(&self) -> &Location {
        &self.location
    }

    fn sqlite_err(&self, what: &str) -> impl Fn(rusqlite::Error) -> Error + '_ {
        let path = match &self.location {
            Location::Sqlite(p) => p.clone(),
            Location::Postgres(u) => PathBuf::from(mask_url(u)),
        };
        let what = what.to_string();
        move |source| {
            let hint = match source.sqlite_error_code() {
                Some(rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked) => {
                    format!(
                        "{what} (locked by another writer for more than {} s)",
                        SQLITE_BUSY_TIMEOUT.as_secs()
                    )
                }
                Some(rusqlite::ErrorCode::ReadOnly) => {
                    format!("{what} (the file or its folder is read-only)")
                }
                _ => what.clone(),
            };
            Error::Sqlite {
                path: path.clone(),
                what: hint,
                source,
            }
        }
    }

    fn pg_err(&self, what: &str) -> impl Fn(postgres::Error) -> Error + '_ {
        let url = self.location.display();
        let what = what.to_string();
        move |source| Error::Postgres {
            url: url.clone(),
            what: what.clone(),
            source,
        }
    }

    /// The highest applied migration (0: none).
    pub fn schema_version(&mut self) -> Result<i64> {
        let q = "SELECT COALESCE(MAX(version), 0) FROM schema_migrations";
        match &mut self.conn {
            Conn::Sqlite(c) => {
                let r = c.query_row(q, [], |r| r.get::<_, i64>(0));
                r.map_err(self.sqlite_err("reading the schema version"))
            }
            Conn::Postgres(c) => {
                let r = c.query_one(q, &[]).and_then(|r| r.try_get::<_, i64>(0));
                r.map_err(self.pg_err("reading the schema version"))
            }
        }
    }

    /// Applies the migrations not yet applied, each in a transaction with its
    /// `schema_migrations` row (PostgreSQL: under an advisory lock, so cells
    /// starting together migrate once). Returns the version reached.
    pub fn migrate(&mut self) -> Result<i64> {
        let dialect = match self.conn {
            Conn::Sqlite(_) => Dialect::Sqlite,
            Conn::Postgres(_) => Dialect::Postgres,
        };
        match &mut self.conn {
            Conn::Sqlite(c) => {
                let r = c.execute(schema::MIGRATIONS_TABLE, []);
                r.map_err(self.sqlite_err("creating schema_migrations"))?;
            }
            Conn::Postgres(c) => {
                let r = c.batch_execute(
                    "SELECT pg_advisory_lock(7154218); CREATE TABLE IF NOT EXISTS schema_migrations (\
                     version BIGINT PRIMARY KEY, description TEXT NOT NULL, applied_at TEXT NOT NULL)",
                );
                r.map_err(self.pg_err("creating schema_migrations"))?;
            }
        }
        let found = self.schema_version()?;
        if found > schema::LATEST {
            return Err(Error::NewerSchema {
                db: self.location.display(),
                found,
                known: schema::LATEST,
            });
        }
        for m in schema::MIGRATIONS.iter().filter(|m| m.version > found) {
            let what = format!("migration {} ({})", m.version, m.description);
            let record =
                "INSERT INTO schema_migrations (version, description, applied_at) VALUES (?, ?, ?)";
            let vals = vec![
                Value::Int(m.version),
                text(m.description),
                text(&now_text()),
            ];
            match &mut self.conn {
                Conn::Sqlite(c) => {
                    let r = (|| {
                        let tx =
                            c.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
                        for s in m.sql {
                            tx.execute(&sql(s, dialect), [])?;
                        }
                        tx.execute(record, rusqlite::params_from_iter(vals.iter()))?;
                        tx.commit()
                    })();
                    r.map_err(self.sqlite_err(&what))?;
                }
                Conn::Postgres(c) => {
                    let r = (|| {
                        let mut tx = c.transaction()?;
                        for s in m.sql {
                            tx.batch_execute(&sql(s, dialect))?;
                        }
                        let p = pg_params(&vals);
                        let refs: Vec<&(dyn postgres::types::ToSql + Sync)> =
                            p.iter().map(|b| b.as_ref()).collect();
                        tx.execute(sql(record, dialect).as_str(), &refs)?;
                        tx.commit()
                    })();
                    r.map_err(self.pg_err(&what))?;
                }
            }
        }
        if let Conn::Postgres(c) = &mut self.conn {
            let r = c.batch_execute("SELECT pg_advisory_unlock(7154218)");
            r.map_err(self.pg_err("releasing the migration lock"))?;
        }
        self.schema_version()
    }

    /// Writes one part with its features, defects and files in one
    /// transaction; returns its id.
    pub fn insert(&mut self, r: &PartRecord) -> Result<i64> {
        let part = part_values(r);
        match &mut self.conn {
            Conn::Sqlite(c) => {
                let res = (|| {
                    let tx =
                        c.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
                    let id: i64 = tx.query_row(
                        INSERT_PART,
                        rusqlite::params_from_iter(part.iter()),
                        |row| row.get(0),
                    )?;
                    for (s, v) in child_rows(id, r) {
                        tx.execute(s, rusqlite::params_from_iter(v.iter()))?;
                    }
                    tx.commit()?;
                    Ok(id)
                })();
                res.map_err(self.sqlite_err(&format!("writing part `{}`", r.scan_id)))
            }
            Conn::Postgres(c) => {
                let res = (|| {
                    let mut tx = c.transaction()?;
                    let p = pg_params(&part);
                    let refs: Vec<&(dyn postgres::types::ToSql + Sync)> =
                        p.iter().map(|b| b.as_ref()).collect();
                    let id: i64 = tx
                        .query_one(sql(INSERT_PART, Dialect::Postgres).as_str(), &refs)?
                        .try_get(0)?;
                    for (s, v) in child_rows(id, r) {
                        let p = pg_params(&v);
                        let refs: Vec<&(dyn postgres::types::ToSql + Sync)> =
                            p.iter().map(|b| b.as_ref()).collect();
                        tx.execute(sql(s, Dialect::Postgres).as_str(), &refs)?;
                    }
                    tx.commit()?;
                    Ok(id)
                })();
                res.map_err(self.pg_err(&format!("writing part `{}`", r.scan_id)))
            }
        }
    }

    /// Parts recorded.
    pub fn count_parts(&mut self) -> Result<i64> {
        let q = "SELECT COUNT(*) FROM parts";
        match &mut self.conn {
            Conn::Sqlite(c) => {
                let r = c.query_row(q, [], |r| r.get::<_, i64>(0));
                r.map_err(self.sqlite_err("counting parts"))
            }
            Conn::Postgres(c) => {
                let r = c.query_one(q, &[]).and_then(|r| r.try_get::<_, i64>(0));
                r.map_err(self.pg_err("counting parts"))
            }
        }
    }

    /// The feature rows selected by `filter`, ordered by feature, then time.
    pub fn feature_rows(&mut self, filter: &Filter) -> Result<Vec<FeatureRow>> {
        let (q, v) = select(filter);
        match &mut self.conn {
            Conn::Sqlite(c) => {
                let r = (|| {
                    let mut st = c.prepare(&q)?;
                    let rows = st.query_map(rusqlite::params_from_iter(v.iter()), |r| {
                        Ok(FeatureRow {
                            part_id: r.get(0)?,
                            scan_id: r.get(1)?,
                            run_id: r.get(2)?,
                            inspected_at: r.get(3)?,
                            inspected_unix_s: r.get(4)?,
                            verdict: r.get(5)?,
                            name: r.get(6)?,
                            value: r.get(7)?,
                            unit: r.get(8)?,
                            lsl: r.get(9)?,
                            usl: r.get(10)?,
                        })
                    })?;
                    rows.collect::<rusqlite::Result<Vec<_>>>()
                })();
                r.map_err(self.sqlite_err("reading features"))
            }
            Conn::Postgres(c) => {
                let r = (|| {
                    let p = pg_params(&v);
                    let refs: Vec<&(dyn postgres::types::ToSql + Sync)> =
                        p.iter().map(|b| b.as_ref()).collect();
                    let rows = c.query(sql(&q, Dialect::Postgres).as_str(), &refs)?;
                    rows.iter()
                        .map(|r| {
                            Ok(FeatureRow {
                                part_id: r.try_get(0)?,
                                scan_id: r.try_get(1)?,
                                run_id: r.try_get(2)?,
                                inspected_at: r.try_get(3)?,
                                inspected_unix_s: r.try_get(4)?,
                                verdict: r.try_get(5)?,
                                name: r.try_get(6)?,
                                value: r.try_get(7)?,
                                unit: r.try_get(8)?,
                                lsl: r.try_get(9)?,
                                usl: r.try_get(10)?,
                            })
                        })
                        .collect::<Result<Vec<_>, postgres::Error>>()
                })();
                r.map_err(self.pg_err("reading features"))
            }
        }
    }
}

fn open_sqlite(path: &Path) -> Result<rusqlite::Connection> {
    let err = |what: &str| {
        let what = what.to_string();
        move |source| Error::Sqlite {
            path: path.to_path_buf(),
            what: what.clone(),
            source,
        }
    };
    if path.is_dir() {
        return Err(Error::invalid(
            "database",
            format!("{} is a folder, not a SQLite file", path.display()),
        ));
    }
    let c = rusqlite::Connection::open(path)
        .map_err(err("opening (does its folder exist, and is it writable?)"))?;
    c.busy_timeout(SQLITE_BUSY_TIMEOUT)
        .map_err(err("setting the busy timeout"))?;
    c.execute_batch("PRAGMA foreign_keys = ON")
        .map_err(err("enabling foreign keys"))?;
    Ok(c)
}

fn open_postgres(url: &str) -> Result<postgres::Client> {
    let err = |what: &str| {
        let what = what.to_string();
        move |source| Error::Postgres {
            url: mask_url(url),
            what: what.clone(),
            source,
        }
    };
    let mut cfg: postgres::Config = url.parse().map_err(err("parsing the URL"))?;
    if cfg.get_connect_timeout().is_none() {
        cfg.connect_timeout(POSTGRES_CONNECT_TIMEOUT);
    }
    cfg.connect(postgres::NoTls)
        .map_err(err("connecting (is the server up and reachable?)"))
}
