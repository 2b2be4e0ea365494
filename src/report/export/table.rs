//! An aligned text table for the terminal: text left, numbers right.

use super::{Format, rows, summary};
use crate::report::Report;
use std::io::{self, Write};

#[derive(Clone, Copy, Debug, Default)]
pub struct Table;

impl Format<Report> for Table {
    fn name(&self) -> &'static str {
        "table"
    }

    fn extension(&self) -> &'static str {
        "txt"
    }

    fn write(&self, report: &Report, out: &mut dyn Write) -> io::Result<()> {
        for line in summary(report) {
            writeln!(out, "{line}")?;
        }
        writeln!(out)?;
        let (header, rows) = rows(report);
        let widths: Vec<usize> = (0..header.len())
            .map(|c| rows.iter().map(|r| r[c].chars().count()).chain([header[c].len()]).max().unwrap_or(0))
            .collect();
        let line = |cells: &[&str]| {
            let parts: Vec<String> = cells
                .iter()
                .enumerate()
                .map(
                    |(c, s)| if c == 0 { format!("{s:<w$}", w = widths[c]) } else { format!("{s:>w$}", w = widths[c]) },
                )
                .collect();
            parts.join("  ")
        };
        writeln!(out, "{}", line(&header))?;
        let mut previous: Option<&str> = None;
        for r in &rows {
            // A blank line between curves.
            if previous.is_some_and(|p| p != r[0]) {
                writeln!(out)?;
            }
            previous = Some(&r[0]);
            let cells: Vec<&str> = r.iter().map(String::as_str).collect();
            writeln!(out, "{}", line(&cells))?;
        }
        Ok(())
    }
}
