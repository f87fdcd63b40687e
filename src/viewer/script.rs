//! The viewer's scripts (`catoptric view --script FILE`): timed input for unattended runs.
//!
//! One event per line, `TICK EVENT [ARGS]`, where TICK is the viewer frame (0, 1, 2, …) before
//! whose rendering the event applies; `#` starts a comment.
//!
//! ```text
//! 0   drag 120 -30        # orbit: pixels right, down
//! 4   pan 20 0            # pan: pixels
//! 6   zoom 2              # wheel steps (positive: closer)
//! 8   key C               # a key (names as in the help: W A S D Q Z P C [ ] + - T O K F E R H F12 Escape)
//! 9   wait-overlay        # block until the error overlay of the view is ready
//! ```

use super::Input;

/// A parse error: the line and what is wrong.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("line {line}: {message}")]
pub struct ScriptError {
    pub line: usize,
    pub message: String,
}

/// Most events a script may hold, and the latest tick it may name.
pub const MAX_EVENTS: usize = 100_000;
pub const MAX_TICK: u64 = 1_000_000;

/// The events of a script, sorted by tick (stable: a tick's events keep their order).
pub fn parse(text: &str) -> Result<Vec<(u64, Input)>, ScriptError> {
    let mut out = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let body = raw.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let err = |message: String| ScriptError { line, message };
        let mut words = body.split_whitespace();
        let tick: u64 = words
            .next()
            .and_then(|w| w.parse().ok())
            .filter(|&t| t <= MAX_TICK)
            .ok_or_else(|| {
                err(format!(
                    "expected a tick 0 to {MAX_TICK} first, got {body:?}"
                ))
            })?;
        let event = words
            .next()
            .ok_or_else(|| err("expected an event".into()))?;
        let mut num = |what: &str| -> Result<f64, ScriptError> {
            words
                .next()
                .and_then(|w| w.parse::<f64>().ok())
                .filter(|v| v.is_finite() && v.abs() <= 1e5)
                .ok_or_else(|| err(format!("{event}: expected {what}, a number within ±1e5")))
        };
        let input = match event {
            "drag" => Input::Orbit(num("dx")?, num("dy")?),
            "pan" => Input::Pan(num("dx")?, num("dy")?),
            "zoom" => Input::Zoom(num("steps")?),
            "key" => {
                let name = words
                    .next()
                    .ok_or_else(|| err("key: expected a key name".into()))?;
                Input::Key(super::Key::from_name(name).ok_or_else(|| {
                    err(format!(
                        "key: unknown key {name:?} (see `catoptric view --help`)"
                    ))
                })?)
            }
            "wait-overlay" => Input::WaitOverlay,
            other => {
                return Err(err(format!(
                    "unknown event {other:?}: drag, pan, zoom, key or wait-overlay"
                )))
            }
        };
        if let Some(extra) = words.next() {
            return Err(err(format!("unexpected {extra:?} after the event")));
        }
        if out.len() >= MAX_EVENTS {
            return Err(err(format!("more than {MAX_EVENTS} events")));
        }
        out.push((tick, input));
    }
    out.sort_by_key(|(t, _)| *t);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::Key;
    use super::*;

    #[test]
    fn events_parse_in_tick_order_and_errors_name_the_line() {
        let s = parse("# c\n5 key C\n0 drag 10 -2\n\n3 zoom 1.5 # in\n5 wait-overlay\n").unwrap();
        assert_eq!(
            s,
            vec![
                (0, Input::Orbit(10.0, -2.0)),
                (3, Input::Zoom(1.5)),
                (5, Input::Key(Key::Cpvv)),
                (5, Input::WaitOverlay),
            ]
        );
        assert_eq!(
            parse("0 key C\n1 key Nope\n").unwrap_err(),
            ScriptError {
                line: 2,
                message: "key: unknown key \"Nope\" (see `catoptric view --help`)".into()
            }
        );
        assert_eq!(parse("x drag 1 2").unwrap_err().line, 1);
        assert_eq!(parse("0 drag 1").unwrap_err().line, 1);
        assert_eq!(parse("0 drag 1 NaN").unwrap_err().line, 1);
        assert_eq!(parse("0 zoom 1 2").unwrap_err().line, 1);
    }
}
