//! CommonRoad lanelet XML → [`LaneletMap`] (streaming, quick-xml).

use quick_xml::events::{BytesStart, Event};
use quick_xml::reader::Reader;

use super::{Lanelet, LaneletMap, MapError};

#[derive(Default)]
struct Partial {
    id: Option<u64>,
    id_text: String,
    left: Vec<[f64; 2]>,
    right: Vec<[f64; 2]>,
    predecessors: Vec<u64>,
    successors: Vec<u64>,
    adjacent_left: Option<(u64, bool)>,
    adjacent_right: Option<(u64, bool)>,
    types: Vec<String>,
}

fn attr(e: &BytesStart, key: &[u8]) -> Option<String> {
    e.attributes()
        .flatten()
        .find(|a| a.key.as_ref() == key)
        .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
}

/// Parses CommonRoad 2020a XML; only lanelets are read (traffic signs, intersections and
/// obstacles are skipped). `file` names the source in errors.
pub fn parse_lanelet_xml(text: &str, file: &str) -> Result<LaneletMap, MapError> {
    let mut reader = Reader::from_str(text);
    reader.config_mut().trim_text(true);
    let mut name = String::new();
    let mut lanelets = Vec::new();
    let mut stack: Vec<Vec<u8>> = Vec::new();
    let mut cur: Option<Partial> = None;
    let mut px: Option<f64> = None;
    let mut py: Option<f64> = None;
    let lanelet_err = |p: &Partial, message: String| MapError::Lanelet {
        file: file.to_string(),
        lanelet: p.id_text.clone(),
        message,
    };
    loop {
        let ev = reader.read_event().map_err(|e| MapError::Xml {
            file: file.to_string(),
            position: reader.error_position(),
            message: e.to_string(),
        })?;
        // `<a/>` comes as Empty and never gets an End event.
        let (ev, is_empty) = match ev {
            Event::Empty(e) => (Event::Start(e), true),
            other => (other, false),
        };
        match ev {
            Event::Start(e) => {
                let tag = e.name().as_ref().to_vec();
                match tag.as_slice() {
                    b"commonRoad" => name = attr(&e, b"benchmarkID").unwrap_or_default(),
                    b"lanelet" if stack.last().map(|t| t.as_slice()) == Some(b"commonRoad") => {
                        let id_text = attr(&e, b"id").unwrap_or_default();
                        cur = Some(Partial {
                            id: id_text.trim().parse().ok(),
                            id_text,
                            ..Default::default()
                        });
                    }
                    b"predecessor" | b"successor" | b"adjacentLeft" | b"adjacentRight" => {
                        if let Some(p) = cur.as_mut() {
                            let r = attr(&e, b"ref").and_then(|r| r.trim().parse::<u64>().ok());
                            let Some(r) = r else {
                                return Err(lanelet_err(
                                    p,
                                    format!(
                                        "<{}> without a numeric ref",
                                        String::from_utf8_lossy(&tag)
                                    ),
                                ));
                            };
                            let same = attr(&e, b"drivingDir").as_deref() != Some("opposite");
                            match tag.as_slice() {
                                b"predecessor" => p.predecessors.push(r),
                                b"successor" => p.successors.push(r),
                                b"adjacentLeft" => p.adjacent_left = Some((r, same)),
                                _ => p.adjacent_right = Some((r, same)),
                            }
                        }
                    }
                    b"point" => {
                        px = None;
                        py = None;
                    }
                    _ => {}
                }
                if !is_empty {
                    stack.push(tag);
                }
            }
            Event::Text(t) => {
                let Some(p) = cur.as_mut() else { continue };
                let depth = stack.len();
                let top = stack.last().map(|t| t.as_slice());
                let txt = t
                    .unescape()
                    .map_err(|e| lanelet_err(p, format!("bad text: {e}")))?;
                match top {
                    Some(b"x") | Some(b"y")
                        if depth >= 4
                            && stack[depth - 2] == b"point"
                            && (stack[depth - 3] == b"leftBound"
                                || stack[depth - 3] == b"rightBound") =>
                    {
                        let v: f64 = txt.trim().parse().map_err(|_| {
                            lanelet_err(p, format!("'{}' is not a number", txt.trim()))
                        })?;
                        if !v.is_finite() {
                            return Err(lanelet_err(p, format!("non-finite coordinate {v}")));
                        }
                        if top == Some(b"x") {
                            px = Some(v);
                        } else {
                            py = Some(v);
                        }
                    }
                    Some(b"laneletType") => p.types.push(txt.trim().to_string()),
                    _ => {}
                }
            }
            Event::End(e) => {
                let tag = e.name().as_ref().to_vec();
                stack.pop();
                match tag.as_slice() {
                    b"point" => {
                        if let Some(p) = cur.as_mut() {
                            let parent = stack.last().map(|t| t.as_slice());
                            if parent == Some(b"leftBound") || parent == Some(b"rightBound") {
                                let (Some(x), Some(y)) = (px, py) else {
                                    return Err(lanelet_err(p, "point without x or y".into()));
                                };
                                if parent == Some(b"leftBound") {
                                    p.left.push([x, y]);
                                } else {
                                    p.right.push([x, y]);
                                }
                            }
                        }
                    }
                    b"lanelet" if stack.last().map(|t| t.as_slice()) == Some(b"commonRoad") => {
                        if let Some(p) = cur.take() {
                            let Some(id) = p.id else {
                                return Err(lanelet_err(&p, "missing or non-numeric id".into()));
                            };
                            if p.left.len() < 2 || p.right.len() < 2 {
                                return Err(lanelet_err(
                                    &p,
                                    "a bound has fewer than two points".into(),
                                ));
                            }
                            lanelets.push(Lanelet {
                                id,
                                left: p.left,
                                right: p.right,
                                predecessors: p.predecessors,
                                successors: p.successors,
                                adjacent_left: p.adjacent_left,
                                adjacent_right: p.adjacent_right,
                                types: p.types,
                            });
                        }
                    }
                    _ => {}
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if lanelets.is_empty() {
        return Err(MapError::Empty {
            file: file.to_string(),
        });
    }
    if name.is_empty() {
        name = file.trim_end_matches(".xml").to_string();
    }
    Ok(LaneletMap::new(name, lanelets))
}
