//! The schema, as versioned migrations applied in order and recorded in
//! `schema_migrations` (version, description, applied_at). One list serves
//! SQLite and PostgreSQL: the tables and columns are the same, and only the
//! id column of `parts` is spelled per dialect (SQLite's
//! `INTEGER PRIMARY KEY AUTOINCREMENT`, PostgreSQL's `BIGSERIAL PRIMARY KEY`).
//! Column types are those both accept: TEXT, BIGINT, DOUBLE PRECISION.
//!
//! A database whose highest version is above [`LATEST`] was written by a newer
//! build and is refused rather than written into.

/// SQL dialect of a store.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dialect {
    Sqlite,
    Postgres,
}

/// One migration.
pub struct Migration {
    pub version: i64,
    pub description: &'static str,
    /// Statements, `{ID}` standing for the dialect's auto-increment key.
    pub sql: &'static [&'static str],
}

/// The bookkeeping table, created before any migration.
pub const MIGRATIONS_TABLE: &str = "CREATE TABLE IF NOT EXISTS schema_migrations (\
     version BIGINT PRIMARY KEY, description TEXT NOT NULL, applied_at TEXT NOT NULL)";

/// Every migration, oldest first.
pub const MIGRATIONS: &[Migration] = &[Migration {
    version: 1,
    description: "parts, features, defects, files",
    sql: &[
        "CREATE TABLE parts (\
                id {ID}, \
                scan_id TEXT NOT NULL, \
                run_id TEXT NOT NULL, \
                inspected_at TEXT NOT NULL, \
                inspected_unix_s DOUBLE PRECISION NOT NULL, \
                verdict TEXT NOT NULL, \
                reason TEXT NOT NULL, \
                reference TEXT NOT NULL, \
                scan_path TEXT NOT NULL, \
                report_dir TEXT NOT NULL, \
                inspection_json TEXT NOT NULL)",
        "CREATE INDEX parts_time ON parts (inspected_unix_s)",
        "CREATE INDEX parts_run ON parts (run_id)",
        "CREATE TABLE features (\
                part_id BIGINT NOT NULL REFERENCES parts(id), \
                name TEXT NOT NULL, \
                value DOUBLE PRECISION NOT NULL, \
                unit TEXT NOT NULL, \
                lsl DOUBLE PRECISION, \
                usl DOUBLE PRECISION, \
                PRIMARY KEY (part_id, name))",
        "CREATE INDEX features_name ON features (name)",
        "CREATE TABLE defects (\
                part_id BIGINT NOT NULL REFERENCES parts(id), \
                idx BIGINT NOT NULL, \
                decision TEXT NOT NULL, \
                sign BIGINT NOT NULL, \
                centre_x_m DOUBLE PRECISION NOT NULL, \
                centre_y_m DOUBLE PRECISION NOT NULL, \
                centre_z_m DOUBLE PRECISION NOT NULL, \
                peak_mm DOUBLE PRECISION NOT NULL, \
                area_mm2 DOUBLE PRECISION NOT NULL, \
                region TEXT, \
                PRIMARY KEY (part_id, idx))",
        "CREATE TABLE files (\
                part_id BIGINT NOT NULL REFERENCES parts(id), \
                name TEXT NOT NULL, \
                path TEXT NOT NULL, \
                PRIMARY KEY (part_id, name))",
    ],
}];

/// The newest schema version this build knows.
pub const LATEST: i64 = 1;

/// A statement in the dialect.
///
/// ```
/// use results::schema::{sql, Dialect};
/// assert_eq!(sql("id {ID}", Dialect::Postgres), "id BIGSERIAL PRIMARY KEY");
/// assert_eq!(sql("a = ? AND b = ?", Dialect::Postgres), "a = $1 AND b = $2");
/// assert_eq!(sql("a = ?", Dialect::Sqlite), "a = ?");
/// ```
pub fn sql(statement: &str, d: Dialect) -> String {
    let s = statement.replace(
        "{ID}",
        match d {
            Dialect::Sqlite => "INTEGER PRIMARY KEY AUTOINCREMENT",
            Dialect::Postgres => "BIGSERIAL PRIMARY KEY",
        },
    );
    match d {
        Dialect::Sqlite => s,
        Dialect::Postgres => {
            // `?` placeholders → `$1`, `$2`, … (no statement here has a `?` in a literal).
            let mut o = String::with_capacity(s.len() + 8);
            let mut n = 0;
            for c in s.chars() {
                if c == '?' {
                    n += 1;
                    o += &format!("${n}");
                } else {
                    o.push(c);
                }
            }
            o
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_ascend_from_one_and_latest_is_the_last() {
        for (i, m) in MIGRATIONS.iter().enumerate() {
            assert_eq!(m.version, i as i64 + 1);
        }
        assert_eq!(MIGRATIONS.last().map(|m| m.version), Some(LATEST));
    }
}
