//! Markdown: the summary as a list and every point as a table (docs/report.md).

use super::{Format, rows, summary};
use crate::report::Report;
use std::io::{self, Write};

#[derive(Clone, Copy, Debug, Default)]
pub struct Markdown;

impl Format<Report> for Markdown {
    fn name(&self) -> &'static str {
        "markdown"
    }

    fn extension(&self) -> &'static str {
        "md"
    }

    fn write(&self, report: &Report, out: &mut dyn Write) -> io::Result<()> {
        for line in summary(report) {
            writeln!(out, "- {line}")?;
        }
        writeln!(out)?;
        let (header, rows) = rows(report);
        writeln!(out, "| {} |", header.join(" | "))?;
        let align: Vec<&str> = (0..header.len()).map(|c| if c == 0 { "---" } else { "---:" }).collect();
        writeln!(out, "| {} |", align.join(" | "))?;
        for r in rows {
            writeln!(out, "| {} |", r.join(" | "))?;
        }
        Ok(())
    }
}
