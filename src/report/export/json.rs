//! JSON: the whole [`Report`] (settings, reference, every point, crossovers).

use super::Format;
use crate::report::Report;
use std::io::{self, Write};

#[derive(Clone, Copy, Debug, Default)]
pub struct Json;

impl Format<Report> for Json {
    fn name(&self) -> &'static str {
        "json"
    }

    fn extension(&self) -> &'static str {
        "json"
    }

    fn write(&self, report: &Report, out: &mut dyn Write) -> io::Result<()> {
        serde_json::to_writer_pretty(&mut *out, report).map_err(io::Error::other)?;
        writeln!(out)
    }
}
