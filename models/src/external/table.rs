//! The external cohort's table, `external.csv` (written by `hemopinn cohort external`: one
//! row per subject, a header of column names), read back by column name for the studies of
//! our tree against PWDB's subjects (`models/examples/`). The table is ours and flat (no
//! quoting, no commas inside a field), so splitting each line is the whole parser.

use std::path::{Path, PathBuf};

/// What could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file.
    #[error("reading {path}: {source}")]
    Io {
        /// The table's path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A column the reader needs is not in the header.
    #[error("{path}: no column '{name}' (remake the table with `hemopinn cohort external`)")]
    Column {
        /// The table's path.
        path: PathBuf,
        /// The column asked for.
        name: String,
    },
}

/// The table: its header and its rows, each a field per column.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalTable {
    path: PathBuf,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

/// A column's position, from [`ExternalTable::column`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column(usize);

/// One subject's row.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a>(&'a [String]);

impl ExternalTable {
    /// Reads the table at `path`.
    pub fn read(path: &Path) -> Result<Self, TableError> {
        let text = std::fs::read_to_string(path).map_err(|source| TableError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self::parse(path, &text))
    }

    /// The table in `text` (read from `path`, which errors name).
    pub fn parse(path: &Path, text: &str) -> Self {
        let mut lines = text.lines().filter(|l| !l.is_empty());
        let split = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
        Self {
            path: path.to_path_buf(),
            header: lines.next().map(split).unwrap_or_default(),
            rows: lines.map(split).collect(),
        }
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Result<Column, TableError> {
        self.header
            .iter()
            .position(|c| c == name)
            .map(Column)
            .ok_or_else(|| TableError::Column {
                path: self.path.clone(),
                name: name.to_string(),
            })
    }

    /// The rows of the subjects that were solved (status "ok"), in the table's order.
    pub fn solved(&self) -> Result<Vec<Row<'_>>, TableError> {
        let status = self.column("status")?;
        Ok(self
            .rows
            .iter()
            .map(|r| Row(r))
            .filter(|r| r.text(status) == "ok")
            .collect())
    }
}

impl Row<'_> {
    /// The field in column `c` as written ("" past the row's end).
    pub fn text(&self, c: Column) -> &str {
        self.0.get(c.0).map_or("", String::as_str)
    }

    /// The field in column `c` as a number (NaN where it is not one).
    pub fn value(&self, c: Column) -> f64 {
        self.text(c).parse().unwrap_or(f64::NAN)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_found_by_name_and_a_missing_one_is_named() {
        let path = Path::new("C/external.csv");
        let t = ExternalTable::parse(
            path,
            "number,half,status,sv_ml\n1,calibration,ok,65.5\n2,held_out,failed,\n",
        );
        let (number, sv) = (t.column("number").unwrap(), t.column("sv_ml").unwrap());
        let solved = t.solved().unwrap();
        assert_eq!(solved.len(), 1);
        assert_eq!(solved[0].text(number), "1");
        assert_eq!(solved[0].value(sv), 65.5);
        let e = t.column("cfpwv_m_s").unwrap_err().to_string();
        assert!(e.contains("C/external.csv") && e.contains("'cfpwv_m_s'"), "{e}");
        assert!(
            t.rows[1]
                .get(3)
                .is_some_and(|v| Row(&t.rows[1]).value(Column(3)).is_nan() && v.is_empty())
        );
    }
}
