//! The pbrt snippets parse as pbrt-v3 and pbrt-v4 scene text: a small tokenizer
//! and statement checker following each version's file-format documentation
//! (v3: "point"/"rgb" parameter types; v4: "point3", plain "point" rejected).

mod common;

use common::*;
use probecut::convert::Options;
use probecut::emit::pbrt::{Pbrt, PbrtVersion};
use probecut::emit::{Document, SourceInfo, Style};
use probecut::frame::Frame;
use probecut::output::to_string;
use probecut::probe::read::{LayoutChoice, read_probe};

#[derive(Debug, PartialEq)]
enum Token {
    Ident(String),
    Str(String),
    Num(f64),
    Open,
    Close,
}

fn tokenize(text: &str) -> Vec<Token> {
    let mut out = Vec::new();
    let mut chars = text.chars().peekable();
    while let Some(&c) = chars.peek() {
        match c {
            '#' => while chars.next().is_some_and(|c| c != '\n') {},
            c if c.is_whitespace() => {
                chars.next();
            }
            '[' => {
                chars.next();
                out.push(Token::Open);
            }
            ']' => {
                chars.next();
                out.push(Token::Close);
            }
            '"' => {
                chars.next();
                let s: String = chars.by_ref().take_while(|&c| c != '"').collect();
                out.push(Token::Str(s));
            }
            _ => {
                let mut s = String::new();
                while let Some(&c) = chars.peek() {
                    if c.is_whitespace() || c == '[' || c == ']' || c == '"' {
                        break;
                    }
                    s.push(c);
                    chars.next();
                }
                match s.parse::<f64>() {
                    Ok(v) => out.push(Token::Num(v)),
                    Err(_) => {
                        assert!(s.chars().all(|c| c.is_ascii_alphabetic()), "bad token {s:?}");
                        out.push(Token::Ident(s));
                    }
                }
            }
        }
    }
    out
}

/// Checks the statements; returns the distant lights' (from, L) pairs.
fn check(text: &str, version: u8) -> Vec<([f64; 3], [f64; 3])> {
    let tokens = tokenize(text);
    let mut i = 0;
    let mut depth = 0i32;
    let mut lights = Vec::new();
    let numbers = |i: &mut usize, n: usize| -> Vec<f64> {
        let mut v = Vec::new();
        for _ in 0..n {
            match &tokens[*i] {
                Token::Num(x) => v.push(*x),
                t => panic!("expected a number, got {t:?}"),
            }
            *i += 1;
        }
        v
    };
    while i < tokens.len() {
        let Token::Ident(stmt) = &tokens[i] else { panic!("expected a statement, got {:?}", tokens[i]) };
        i += 1;
        match stmt.as_str() {
            "AttributeBegin" => depth += 1,
            "AttributeEnd" => {
                depth -= 1;
                assert!(depth >= 0, "unbalanced AttributeEnd");
            }
            "Rotate" => drop(numbers(&mut i, 4)),
            "Translate" | "Scale" => drop(numbers(&mut i, 3)),
            "LightSource" => {
                assert!(depth > 0, "light outside an attribute block");
                assert_eq!(tokens[i], Token::Str("distant".into()));
                i += 1;
                let (mut from, mut to, mut l) = (None, None, None);
                while let Some(Token::Str(decl)) = tokens.get(i) {
                    i += 1;
                    let mut parts = decl.split_whitespace();
                    let (ty, name) = (parts.next().unwrap(), parts.next().unwrap());
                    assert_eq!(tokens[i], Token::Open, "parameter {decl} needs [ ]");
                    i += 1;
                    let mut values = Vec::new();
                    while let Token::Num(v) = tokens[i] {
                        values.push(v);
                        i += 1;
                    }
                    assert_eq!(tokens[i], Token::Close);
                    i += 1;
                    let point_ty = if version == 3 { "point" } else { "point3" };
                    match name {
                        "from" | "to" => {
                            assert_eq!(ty, point_ty, "pbrt-v{version} point type");
                            assert_eq!(values.len(), 3);
                            let v = [values[0], values[1], values[2]];
                            if name == "from" { from = Some(v) } else { to = Some(v) }
                        }
                        "L" => {
                            assert_eq!(ty, "rgb");
                            assert_eq!(values.len(), 3);
                            l = Some([values[0], values[1], values[2]]);
                        }
                        other => panic!("unexpected parameter {other}"),
                    }
                }
                assert_eq!(to, Some([0.0; 3]));
                let (from, l) = (from.expect("from"), l.expect("L"));
                assert!(from.iter().all(|v| v.is_finite()) && from != [0.0; 3]);
                assert!(l.iter().all(|v| v.is_finite() && *v >= 0.0));
                lights.push((from, l));
            }
            other => panic!("unexpected statement {other}"),
        }
    }
    assert_eq!(depth, 0, "unbalanced AttributeBegin");
    lights
}

#[test]
fn snippets_parse_as_pbrt_v3_and_v4() {
    let path = shipped("quarry_01_latlong.hdr");
    let (probe, decoded) = read_probe(&path, LayoutChoice::Auto).unwrap();
    let outcome = Options { lights: 64, ..Options::default() }.run(&probe).unwrap();
    let c = &outcome.conversion;
    let source = SourceInfo {
        path: path.display().to_string(),
        format: decoded.format.to_string(),
        layout: probe.layout,
        width: probe.width,
        height: probe.height,
    };
    for (version, v) in [(PbrtVersion::V3, 3), (PbrtVersion::V4, 4)] {
        let style =
            Style { pbrt_version: version, pbrt_transform: Some("Rotate -90 1 0 0".into()), ..Style::default() };
        let doc =
            Document::new(source.clone(), &outcome, &Options::default(), style, vec!["a note\nwith a newline".into()]);
        let text = to_string(&Pbrt, &doc);
        let lights = check(&text, v);
        assert_eq!(lights.len(), 64);
        // The written numbers are the lights (f32 precision), directions in pbrt's frame.
        for ((from, l), light) in lights.iter().zip(&c.lights) {
            let d = Frame::Pbrt.from_probe(light.direction);
            for k in 0..3 {
                assert!((from[k] - d[k]).abs() < 1e-6);
                assert!(rel(l[k], light.rgb[k]) < 1e-6);
            }
        }
        if v == 4 {
            assert!(text.contains("after WorldBegin"));
        }
    }
}
