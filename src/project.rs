//! `catoptric project`: reflection points for a list of points (CSV in, CSV out), in the mirror's
//! own frame.
//!
//! Input: a header row with (at least) the columns `x,y,z`; other columns are ignored. Output:
//! `point,solution,x,y,z,rx,ry,rz,residual_rad,status`, one row per reflection point (`status`
//! `ok`, `solution` 0, 1, … sorted by distance from the eye), or one row with empty
//! `rx,ry,rz,residual_rad` and `status` `not_visible` when there is none. When the eye and the
//! point are both on the mirror axis the status is `degenerate`: each row is then a vertex
//! (normal incidence) or one point of a ring of solutions about the axis, or a single row with
//! empty fields when none is visible. Numbers are written in shortest round-trip form. The output
//! is written to a temporary file and renamed, so a failed run leaves no OUT.csv.

use crate::error::CsvError;
use crate::quadric::Mirror;
use crate::reflect::{NotVisibleReason, Options, Precision, Reflections, Solver, Target};
use glam::DVec3;
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;

/// Reads the points of a `catoptric project` input file.
pub fn read_points(path: &Path) -> Result<Vec<DVec3>, CsvError> {
    let name = path.display().to_string();
    let io = |source| CsvError::Io {
        path: name.clone(),
        source,
    };
    // A device such as /dev/zero or a FIFO would be read without end.
    if !std::fs::metadata(path).map_err(io)?.is_file() {
        return Err(io(std::io::Error::other("not a regular file")));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    parse_points(&bytes, &name)
}

/// Parses CSV text with a header containing `x,y,z`. `name` labels error messages.
pub fn parse_points(bytes: &[u8], name: &str) -> Result<Vec<DVec3>, CsvError> {
    let malformed = |message: String| CsvError::Malformed {
        path: name.to_string(),
        message,
    };
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(malformed(
            "the file is empty: expected a header row with the columns x,y,z".into(),
        ));
    }
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = rdr
        .headers()
        .map_err(|e| malformed(format!("cannot read the header row: {e}")))?
        .clone();
    let mut cols = [0usize; 3];
    for (k, want) in ["x", "y", "z"].iter().enumerate() {
        cols[k] = headers.iter().position(|h| h == *want).ok_or_else(|| {
            malformed(format!(
                "line 1: the header has no column `{want}` (found: {}); expected columns x,y,z",
                headers.iter().collect::<Vec<_>>().join(",")
            ))
        })?;
    }
    let needed = cols.iter().max().unwrap() + 1;
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| malformed(format!("unreadable row: {e}")))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() == 1 && rec.get(0) == Some("") {
            continue; // blank line
        }
        if rec.len() < needed {
            return Err(CsvError::BadField {
                path: name.to_string(),
                line,
                column: rec.len() + 1,
                field: headers.get(rec.len()).unwrap_or("").to_string(),
                message: format!(
                    "the row has {} fields, the header needs at least {needed}",
                    rec.len()
                ),
            });
        }
        let mut v = [0.0; 3];
        for k in 0..3 {
            let text = rec.get(cols[k]).unwrap_or("");
            let bad = |message: String| CsvError::BadField {
                path: name.to_string(),
                line,
                column: cols[k] + 1,
                field: ["x", "y", "z"][k].to_string(),
                message,
            };
            let x: f64 = text
                .parse()
                .map_err(|_| bad(format!("`{text}` is not a number")))?;
            if !x.is_finite() {
                return Err(bad(format!("`{text}`: coordinates must be finite")));
            }
            v[k] = x;
        }
        out.push(DVec3::from_array(v));
    }
    if out.is_empty() {
        return Err(malformed("no data rows after the header".into()));
    }
    Ok(out)
}

/// Solves every point (in parallel, through the batched solvers:
/// [`Mirror::reflections_into`]) and returns the reflections in input order. `eye` and
/// `points` are in the frame `mirror`'s pose maps into (the mirror's own frame for the
/// identity pose that `catoptric project` builds), and so are the answers.
pub fn project_points(
    mirror: &Mirror,
    eye: DVec3,
    points: &[DVec3],
    solver: Solver,
    precision: Precision,
) -> Vec<Reflections> {
    const CHUNK: usize = 256;
    let options = Options::new(solver, precision);
    let targets: Vec<Target> = points.iter().map(|&p| Target::Point(p)).collect();
    let mut out = vec![Reflections::NotVisible(NotVisibleReason::NoConvergence); points.len()];
    targets
        .par_chunks(CHUNK)
        .zip(out.par_chunks_mut(CHUNK))
        .for_each(|(t, o)| mirror.reflections_into(eye, t, &options, o));
    out
}

/// Writes the output CSV text for `points` and their `reflections`.
pub fn write_csv(
    points: &[DVec3],
    reflections: &[Reflections],
    out: &mut impl Write,
) -> std::io::Result<()> {
    writeln!(out, "point,solution,x,y,z,rx,ry,rz,residual_rad,status")?;
    for (i, (p, r)) in points.iter().zip(reflections).enumerate() {
        let mut rows: Vec<(DVec3, f64)> = r
            .points()
            .iter()
            .map(|q| (q.point, q.residual_rad))
            .collect();
        if let Reflections::Degenerate(d) = r {
            rows.extend(d.rings.iter().map(|ring| (ring.sample, ring.residual_rad)));
        }
        if rows.is_empty() {
            writeln!(out, "{i},,{},{},{},,,,,{}", p.x, p.y, p.z, r.status())?;
        }
        for (k, (q, res)) in rows.iter().enumerate() {
            writeln!(
                out,
                "{i},{k},{},{},{},{},{},{},{res},{}",
                p.x,
                p.y,
                p.z,
                q.x,
                q.y,
                q.z,
                r.status()
            )?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse_points(text.as_bytes(), "in.csv")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn malformed_inputs_name_line_and_column() {
        assert_eq!(
            err(""),
            "in.csv: the file is empty: expected a header row with the columns x,y,z"
        );
        assert_eq!(
            err("x,y,w\n1,2,3\n"),
            "in.csv: line 1: the header has no column `z` (found: x,y,w); expected columns x,y,z"
        );
        assert_eq!(
            err("x,y,z\n1,2\n"),
            "in.csv, line 2, column 3 (z): the row has 2 fields, the header needs at least 3"
        );
        assert_eq!(
            err("x,y,z\n1,2,3\n1,abc,3\n"),
            "in.csv, line 3, column 2 (y): `abc` is not a number"
        );
        assert_eq!(
            err("x,y,z\n1,NaN,3\n"),
            "in.csv, line 2, column 2 (y): `NaN`: coordinates must be finite"
        );
        assert_eq!(
            err("x,y,z\n1,2,inf\n"),
            "in.csv, line 2, column 3 (z): `inf`: coordinates must be finite"
        );
        assert_eq!(err("x,y,z\n"), "in.csv: no data rows after the header");
    }

    #[test]
    fn extra_columns_are_ignored_and_order_is_free() {
        let p = parse_points(b"id,z,y,x\n7,3,2,1\n", "in.csv").unwrap();
        assert_eq!(p, vec![DVec3::new(1.0, 2.0, 3.0)]);
    }
}
