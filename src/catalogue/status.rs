//! Whether an entry runs: the columns this build leaves out on purpose (a
//! task a body lacks) decide it.

use super::schema::{Column, Entry};

/// Whether an entry can run now.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Status {
    /// Runs; `partial` lists the columns it leaves out, and why.
    Runnable { partial: Vec<String> },
    /// None of its columns can run.
    Needs(Vec<String>),
}

impl Status {
    pub fn runnable(&self) -> bool {
        matches!(self, Status::Runnable { .. })
    }
}

/// Why a column cannot run in this build, if it cannot: its task is left
/// out on its body (with the reason the task gives).
pub fn column_needs(col: &Column) -> Option<String> {
    (!col.task.built_for(col.body)).then(|| {
        let why = col.task.left_out_because(col.body).map_or(String::new(), |w| format!(" ({w})"));
        format!("{} task on the {} body{why}", col.task.name().to_uppercase(), col.body.name().to_uppercase())
    })
}

impl Entry {
    /// Runnable when at least one column is; `partial` names the others.
    pub fn status(&self) -> Status {
        let mut parts: Vec<String> = self.columns.iter().filter_map(column_needs).collect();
        parts.sort();
        parts.dedup();
        if self.columns.iter().any(|c| column_needs(c).is_none()) {
            Status::Runnable { partial: parts }
        } else {
            Status::Needs(parts)
        }
    }
}
