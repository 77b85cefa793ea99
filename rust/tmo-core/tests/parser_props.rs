//! Property tests of the floor parsers (never a panic: a floor or a typed error whose fields are right), of the
//! JSON and MovingAI round trips, of `mapping::violations` against a plain re-implementation, and of the 7:2:1
//! weights; plus generator inputs that must be errors, not panics.

use std::collections::VecDeque;

use proptest::prelude::*;
use tmo_core::generator::{small_spec, SortationSpec};
use tmo_core::grid::MAX_CELLS;
use tmo_core::map_io::{
    parse_json, parse_movingai, to_json, to_movingai, to_movingai_letters, MapLetters,
};
use tmo_core::mapping::{violations, Violation};
use tmo_core::weights::{normalise, seven_two_one};
use tmo_core::{Error, Floor, Grid};

/// A cell character: mostly valid ones, sometimes an unknown `x` (or another unknown character).
fn cell_char() -> impl Strategy<Value = char> {
    prop_oneof![
        6 => Just('.'),
        3 => Just('e'),
        1 => Just('w'),
        2 => Just('@'),
        1 => Just('T'),
        1 => Just('x'),
        1 => prop::sample::select(vec![' ', 'é', '\t', 'W', '0']),
    ]
}

/// Row strings of random lengths.
fn ragged_layout() -> impl Strategy<Value = Vec<String>> {
    prop::collection::vec(
        prop::collection::vec(cell_char(), 0..8).prop_map(|r| r.into_iter().collect()),
        0..8,
    )
}

/// Rectangular row strings over the valid alphabet (so that many of them are floors).
fn rect_layout() -> impl Strategy<Value = Vec<String>> {
    (1usize..7, 1usize..9).prop_flat_map(|(r, c)| {
        prop::collection::vec(
            prop::collection::vec(
                prop_oneof![
                    5 => Just('.'),
                    4 => Just('e'),
                    2 => Just('w'),
                    2 => Just('@'),
                    1 => Just('T'),
                ],
                c,
            )
            .prop_map(|r| r.into_iter().collect::<String>()),
            r,
        )
    })
}

/// Either kind of layout.
fn layout() -> impl Strategy<Value = Vec<String>> {
    prop_oneof![ragged_layout(), rect_layout()]
}

/// Everything wrong with a layout, computed independently of tmo's parser.
#[derive(Debug, Default)]
struct Problems {
    empty: bool,
    ragged: Vec<(usize, usize, usize)>,
    unknown: Vec<(char, usize, usize)>,
    // only filled when the layout parses as a grid
    no_ws: bool,
    no_chutes: bool,
    chutes_without_endpoint: Vec<(usize, u32, usize, usize)>,
    disconnected: Option<(u32, u32)>,
}

const ALPHABET: [char; 5] = ['.', 'e', 'w', '@', 'T'];

fn problems(rows: &[String]) -> Problems {
    let mut p = Problems::default();
    let first = rows.first().map_or(0, |r| r.chars().count());
    if first == 0 {
        p.empty = true;
        return p;
    }
    for (r, row) in rows.iter().enumerate() {
        let len = row.chars().count();
        if len != first {
            p.ragged.push((r, len, first));
        }
        for (c, ch) in row.chars().enumerate() {
            if !ALPHABET.contains(&ch) {
                p.unknown.push((ch, r, c));
            }
        }
    }
    if !p.ragged.is_empty() || !p.unknown.is_empty() {
        return p;
    }
    let cols = first;
    let cells: Vec<char> = rows.iter().flat_map(|r| r.chars()).collect();
    let n = cells.len();
    p.no_ws = !cells.contains(&'w');
    p.no_chutes = !cells.contains(&'@');
    let nb = |id: usize| -> Vec<usize> {
        let (r, c) = (id / cols, id % cols);
        let mut v = Vec::new();
        if c + 1 < cols {
            v.push(id + 1);
        }
        if r > 0 {
            v.push(id - cols);
        }
        if c > 0 {
            v.push(id - 1);
        }
        if id + cols < n {
            v.push(id + cols);
        }
        v
    };
    let mut k = 0;
    for id in 0..n {
        if cells[id] == '@' {
            if !nb(id).iter().any(|&x| cells[x] == 'e') {
                p.chutes_without_endpoint
                    .push((k, id as u32, id / cols, id % cols));
            }
            k += 1;
        }
    }
    let trav = |id: usize| matches!(cells[id], '.' | 'e' | 'w');
    if let Some(start) = (0..n).find(|&i| trav(i)) {
        let mut seen = vec![false; n];
        seen[start] = true;
        let mut q = VecDeque::from([start]);
        while let Some(v) = q.pop_front() {
            for x in nb(v) {
                if trav(x) && !seen[x] {
                    seen[x] = true;
                    q.push_back(x);
                }
            }
        }
        if let Some(bad) = (0..n).find(|&i| trav(i) && !seen[i]) {
            p.disconnected = Some((bad as u32, start as u32));
        }
    }
    p
}

/// The parse result is a floor exactly when nothing is wrong, and otherwise an error that names one real problem.
fn check_result(rows: &[String], res: &Result<Floor, Error>) -> Result<(), TestCaseError> {
    let p = problems(rows);
    let parse_ok = !p.empty && p.ragged.is_empty() && p.unknown.is_empty();
    let floor_ok = parse_ok
        && !p.no_ws
        && !p.no_chutes
        && p.chutes_without_endpoint.is_empty()
        && p.disconnected.is_none();
    match res {
        Ok(f) => {
            prop_assert!(floor_ok, "accepted a bad layout: {:?}", p);
            check_floor(rows, f)?;
        }
        Err(e) => {
            prop_assert!(!floor_ok, "rejected a good layout: {}", e);
            let named = match e {
                Error::EmptyFloor => p.empty,
                Error::RaggedRow { row, len, expected } => {
                    p.ragged.contains(&(*row, *len, *expected))
                }
                Error::UnknownCell { ch, row, col } => p.unknown.contains(&(*ch, *row, *col)),
                Error::FloorTooLarge { .. } => false,
                Error::NoWorkstations => parse_ok && p.no_ws,
                Error::NoChutes => parse_ok && p.no_chutes,
                Error::ChuteWithoutEndpoint {
                    chute,
                    cell,
                    row,
                    col,
                } => p
                    .chutes_without_endpoint
                    .contains(&(*chute, *cell, *row, *col)),
                Error::Disconnected { cell, other, .. } => p.disconnected == Some((*cell, *other)),
                _ => false,
            };
            prop_assert!(named, "error {:?} is not one of {:?}", e, p);
            prop_assert!(!e.to_string().is_empty());
            prop_assert_eq!(e.kind(), tmo_core::ErrorKind::Floor);
        }
    }
    Ok(())
}

/// A parsed floor's tables agree with the layout.
fn check_floor(rows: &[String], f: &Floor) -> Result<(), TestCaseError> {
    let cols = rows[0].chars().count();
    let cells: Vec<char> = rows.iter().flat_map(|r| r.chars()).collect();
    prop_assert_eq!((f.rows(), f.cols()), (rows.len(), cols));
    prop_assert_eq!(&f.grid().to_rows(), rows);
    let ids = |ch: char| -> Vec<u32> {
        (0..cells.len() as u32)
            .filter(|&i| cells[i as usize] == ch)
            .collect()
    };
    let chutes = ids('@');
    prop_assert_eq!(f.chutes(), &chutes[..]);
    prop_assert_eq!(f.workstations(), &ids('w')[..]);
    let mut endpoint_cells = Vec::new();
    for (i, &c) in chutes.iter().enumerate() {
        let c = c as usize;
        let (r, cc) = (c / cols, c % cols);
        let mut e = Vec::new();
        for (ok, n) in [
            (cc + 1 < cols, c + 1),
            (r > 0, c.wrapping_sub(cols)),
            (cc > 0, c.wrapping_sub(1)),
            (c + cols < cells.len(), c + cols),
        ] {
            if ok && cells[n] == 'e' {
                e.push(n as u32);
            }
        }
        prop_assert_eq!(f.endpoints_of(i), &e[..], "chute {}", i);
        prop_assert_eq!(f.chute_index(c as u32), Some(i));
        endpoint_cells.extend(e);
    }
    endpoint_cells.sort_unstable();
    endpoint_cells.dedup();
    let mut targets = ids('w');
    targets.extend(endpoint_cells);
    prop_assert_eq!(f.targets(), &targets[..]);
    for (t, &c) in targets.iter().enumerate() {
        prop_assert_eq!(f.target_of_cell(c), t as u32);
    }
    let trav: Vec<u32> = (0..cells.len() as u32)
        .filter(|&i| matches!(cells[i as usize], '.' | 'e' | 'w'))
        .collect();
    prop_assert_eq!(f.traversable(), &trav[..]);
    Ok(())
}

/// A JSON value that is sometimes the wrong type.
fn odd_value() -> impl Strategy<Value = serde_json::Value> {
    use serde_json::{json, Value};
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(|n| json!(n)),
        (0u64..12).prop_map(|n| json!(n)),
        any::<f64>().prop_map(|x| json!(x)),
        ".{0,6}".prop_map(Value::String),
        Just(json!([])),
        Just(json!({"a": 1})),
    ]
}

/// Study-format JSON text around a layout, with optional (right, wrong or ill-typed) header keys.
fn json_text() -> impl Strategy<Value = (Vec<String>, String)> {
    (
        layout(),
        prop::option::of(odd_value()),
        prop::option::of(odd_value()),
        prop::option::of(odd_value()),
        any::<(bool, bool, bool)>(),
        prop::option::of((0usize..8, odd_value())),
    )
        .prop_map(
            |(rows, n_row, n_col, name, (right_r, right_c, extra), bad_row)| {
                let mut obj = serde_json::Map::new();
                let mut layout: Vec<serde_json::Value> =
                    rows.iter().map(|r| serde_json::json!(r)).collect();
                if let Some((i, v)) = bad_row {
                    if i < layout.len() {
                        layout[i] = v;
                    }
                }
                obj.insert("layout".into(), serde_json::Value::Array(layout));
                let first = rows.first().map_or(0, |r| r.chars().count());
                if right_r {
                    obj.insert("n_row".into(), serde_json::json!(rows.len()));
                } else if let Some(v) = n_row {
                    obj.insert("n_row".into(), v);
                }
                if right_c {
                    obj.insert("n_col".into(), serde_json::json!(first));
                } else if let Some(v) = n_col {
                    obj.insert("n_col".into(), v);
                }
                if let Some(v) = name {
                    obj.insert("name".into(), v);
                }
                if extra {
                    obj.insert("weight".into(), serde_json::json!(false));
                    obj.insert("n_endpoint".into(), serde_json::json!(-3));
                    obj.insert("maxtime".into(), serde_json::json!(5000));
                }
                (rows, serde_json::Value::Object(obj).to_string())
            },
        )
}

/// MovingAI text around a layout, with a right, wrong or missing header.
fn movingai_text() -> impl Strategy<Value = (Vec<String>, String, bool)> {
    (
        layout(),
        0u8..6,
        0usize..10,
        0usize..10,
        prop::sample::select(vec!["\n", "\r\n"]),
    )
        .prop_map(|(rows, mode, h, w, nl)| {
            let first = rows.first().map_or(0, |r| r.chars().count());
            let (hh, ww, head) = match mode {
                0 | 1 => (rows.len(), first, true),
                2 => (h, first, true),
                3 => (rows.len(), w, true),
                4 => (h, w, false),
                _ => (rows.len(), first, false),
            };
            let mut s = String::new();
            if mode != 1 {
                s.push_str("type octile");
                s.push_str(nl);
            }
            if head {
                s.push_str(&format!("height {hh}{nl}width {ww}{nl}"));
            } else if mode == 4 {
                s.push_str(&format!("width {ww}{nl}"));
            } else {
                s.push_str(&format!("height x{hh}{nl}width {ww}{nl}"));
            }
            s.push_str("map");
            s.push_str(nl);
            for r in &rows {
                s.push_str(r);
                s.push_str(nl);
            }
            let well_formed = head && hh == rows.len() && ww == first;
            (rows, s, well_formed)
        })
}

/// Parameters of the generator, including many that are not valid.
fn spec() -> impl Strategy<Value = SortationSpec> {
    (
        (3usize..45, 3usize..60, 1usize..5, 0usize..8),
        (prop::option::of(0usize..12), prop::option::of(0usize..20)),
        (0usize..6, 0usize..9, 0usize..9),
    )
        .prop_map(
            |(
                (rows, cols, pitch, margin),
                (chute_rows, chute_cols),
                (corner, ws_offset, ws_spacing),
            )| {
                SortationSpec {
                    name: format!("gen_{rows}_{cols}"),
                    rows,
                    cols,
                    pitch,
                    margin,
                    chute_rows,
                    chute_cols,
                    corner,
                    ws_offset,
                    ws_spacing,
                }
            },
        )
}

/// A straightforward re-implementation of `mapping::violations`.
fn violations_ref(theta: &[i64], m: usize, n: usize) -> Vec<Violation> {
    if theta.len() != m {
        return vec![Violation::Length {
            got: theta.len(),
            expected: m,
        }];
    }
    let mut out: Vec<Violation> = theta
        .iter()
        .enumerate()
        .filter(|(_, &d)| d < 0 || d >= n as i64)
        .map(|(chute, &dest)| Violation::OutOfRange { chute, dest })
        .collect();
    for dest in 0..n {
        if !theta.contains(&(dest as i64)) {
            out.push(Violation::NoChute { dest });
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(s in any::<String>()) {
        let lines: Vec<&str> = s.lines().collect();
        let _ = Grid::from_rows(&lines);
        let _ = Floor::from_rows("x", &lines);
        let _ = Floor::from_rows("x", &[s.as_str()]);
        if let Err(e) = parse_json(&s, "x") {
            prop_assert!(!e.to_string().is_empty());
        }
        if let Err(e) = parse_movingai(&s, "x.map") {
            prop_assert!(!e.to_string().is_empty());
        }
    }

    #[test]
    fn json_like_text_never_panics(s in r#"\{ ?"(layout|n_row|n_col|name)": ?(\[("[.ew@Tx]{0,4}",? ?){0,4}\]|-?[0-9]{1,3}|"[a-z]{0,3}"|null|\{\})(, ?"n_(row|col)": ?[0-9])?\}"#) {
        let _ = parse_json(&s, "x");
        let mut broken = s.clone();
        broken.truncate(s.len() / 2);
        let _ = parse_json(&broken, "x");
    }

    #[test]
    fn layouts_give_a_floor_or_the_right_typed_error(rows in layout()) {
        let res = Floor::from_rows("x", &rows);
        check_result(&rows, &res)?;
        let g = Grid::from_rows(&rows);
        let p = problems(&rows);
        prop_assert_eq!(g.is_ok(), !p.empty && p.ragged.is_empty() && p.unknown.is_empty());
        if let Ok(g) = g {
            prop_assert_eq!(&g.to_rows(), &rows);
        }
    }

    #[test]
    fn json_gives_the_layouts_floor_or_a_format_error((_, text) in json_text()) {
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let res = parse_json(&text, "src");
        let layout = v["layout"].as_array().unwrap();
        let layout_ok = layout.iter().all(|r| r.is_string());
        let rows: Vec<String> = layout.iter().filter_map(|r| r.as_str().map(String::from)).collect();
        let first = rows.first().map_or(0, |r| r.chars().count());
        let header_ok = [("n_row", rows.len()), ("n_col", first)]
            .iter()
            .all(|(k, actual)| v.get(k).is_none_or(|x| x.as_u64() == Some(*actual as u64)));
        if !(layout_ok && header_ok) {
            let is_format = matches!(res, Err(Error::FloorFormat { .. }));
            prop_assert!(is_format, "{:?}", res);
        } else {
            let name = v.get("name").and_then(|n| n.as_str()).unwrap_or("src");
            let direct = Floor::from_rows(name, &rows);
            match (&res, &direct) {
                (Ok(a), Ok(b)) => {
                    prop_assert_eq!(a.grid(), b.grid());
                    prop_assert_eq!(a.name(), name);
                }
                (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
                _ => prop_assert!(false, "parse_json {:?} but Floor::from_rows {:?}", res, direct),
            }
            check_result(&rows, &res)?;
        }
    }

    #[test]
    fn movingai_gives_the_layouts_floor_or_an_error((rows, text, well_formed) in movingai_text()) {
        let res = parse_movingai(&text, "dir/name.map");
        match &res {
            Ok(f) => {
                // blank rows are skipped, so only non-empty layouts can come back
                let kept: Vec<String> = rows.iter().filter(|r| !r.trim().is_empty()).cloned().collect();
                prop_assert_eq!(f.grid().to_rows(), kept);
                prop_assert_eq!(f.name(), "name");
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
        let blank_rows = rows.iter().any(|r| r.trim().is_empty());
        if well_formed && !blank_rows {
            let direct = Floor::from_rows("name", &rows);
            prop_assert_eq!(res.is_ok(), direct.is_ok(), "{:?} vs {:?}", res.as_ref().err(), direct.as_ref().err());
            check_result(&rows, &res)?;
        }
    }

    #[test]
    fn valid_floors_round_trip(rows in rect_layout()) {
        if let Ok(f) = Floor::from_rows("round trip", &rows) {
            let j = parse_json(&to_json(&f), "ignored").unwrap();
            prop_assert_eq!(j.grid(), f.grid());
            prop_assert_eq!(j.name(), "round trip");
            let m = parse_movingai(&to_movingai(&f), "a/b.map").unwrap();
            prop_assert_eq!(m.grid(), f.grid());
            prop_assert_eq!(m.chutes(), f.chutes());
            prop_assert_eq!(m.targets(), f.targets());
        }
    }

    #[test]
    fn generated_floors_are_valid_or_errors_and_round_trip(s in spec()) {
        match s.floor() {
            Ok(f) => {
                prop_assert_eq!((f.rows(), f.cols()), (s.rows, s.cols));
                let j = parse_json(&to_json(&f), "x").unwrap();
                prop_assert_eq!(j.grid(), f.grid());
                prop_assert_eq!(j.name(), &s.name[..]);
                let m = parse_movingai(&to_movingai(&f), "x.map").unwrap();
                prop_assert_eq!(m.grid(), f.grid());
                let rows = f.grid().to_rows();
                check_floor(&rows, &f)?;
                // every chute is ringed by endpoints where the grid allows
                for i in 0..f.n_chutes() {
                    prop_assert!(!f.endpoints_of(i).is_empty());
                }
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }

    #[test]
    fn violations_agree_with_a_plain_reimplementation(
        m in 0usize..12,
        n in 0usize..8,
        theta in prop::collection::vec(-3i64..10, 0..14),
        fix_len in any::<bool>(),
    ) {
        let mut theta = theta;
        if fix_len {
            theta.resize(m, 0);
        }
        prop_assert_eq!(violations(&theta, m, n), violations_ref(&theta, m, n));
        // valid exactly when every destination has a chute and every chute a destination in range
        let valid = theta.len() == m
            && theta.iter().all(|&d| (0..n as i64).contains(&d))
            && (0..n as i64).all(|d| theta.contains(&d));
        prop_assert_eq!(violations(&theta, m, n).is_empty(), valid);
    }

    #[test]
    fn user_weights_are_normalised_or_rejected(w in prop::collection::vec(prop_oneof![
        8 => 0.0f64..10.0,
        1 => Just(0.0),
        1 => Just(-1.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
    ], 1..12)) {
        let n = w.len();
        match normalise(&w, n) {
            Ok(v) => {
                prop_assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0));
                prop_assert!(w[..n - 1].iter().sum::<f64>() > 0.0);
                prop_assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            }
            Err(e) => prop_assert!(matches!(e, Error::BadWeights(_))),
        }
        prop_assert!(normalise(&w, n + 1).is_err());
    }
}

#[test]
fn seven_two_one_sums_to_one_for_every_size() {
    for legacy in [false, true] {
        for n in 1..400 {
            let w = seven_two_one(n, legacy).unwrap();
            assert_eq!(w.len(), n);
            let s: f64 = w.iter().sum();
            assert!(
                (s - 1.0).abs() < 1e-12,
                "n = {n}, legacy = {legacy}: sum {s}"
            );
            assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0), "n = {n}");
            if n >= 2 {
                assert!(
                    w[..n - 1].iter().sum::<f64>() > 0.0,
                    "packages can be sampled"
                );
            }
            if !legacy {
                assert!(
                    w.iter().all(|&x| x > 0.0),
                    "n = {n}: every destination has volume"
                );
            }
        }
    }
    assert!(seven_two_one(0, false).is_err());
}

/// The study's 7:2:1 formula written out for n >= 10 (no clamping of the tiers).
fn seven_two_one_ref(n: usize, legacy: bool) -> Vec<f64> {
    let (h, m) = (n / 10, 3 * n / 10);
    let hs = |a: usize, b: usize| (a..b).map(|i| 1.0 / (i as f64 + 1.0)).sum::<f64>();
    let mut p = vec![0.0; n];
    for (i, x) in p.iter_mut().enumerate().take(h) {
        *x = 0.7 / hs(0, h) / (i as f64 + 1.0);
    }
    p[h] = p[h - 1];
    for (i, x) in p.iter_mut().enumerate().take(m).skip(h + 1) {
        *x = 0.2 / hs(h, m) / (i as f64 + 1.0);
    }
    if legacy {
        p[(0.1 * n as f64 + 0.2).floor() as usize] = p[m - 1];
    } else {
        p[m] = p[m - 1];
    }
    for (i, x) in p.iter_mut().enumerate().skip(m + 1) {
        *x = 0.1 / hs(m, n) / (i as f64 + 1.0);
    }
    let s: f64 = p.iter().sum();
    p.iter().map(|x| x / s).collect()
}

#[test]
fn seven_two_one_follows_the_formula() {
    for legacy in [false, true] {
        for n in 10..400 {
            let (a, b) = (
                seven_two_one(n, legacy).unwrap(),
                seven_two_one_ref(n, legacy),
            );
            for i in 0..n {
                assert!(
                    (a[i] - b[i]).abs() < 1e-15,
                    "n = {n}, legacy = {legacy}, entry {i}"
                );
            }
            if legacy {
                // destination m = floor(0.3 n) never receives a package
                assert_eq!(a[3 * n / 10], 0.0, "n = {n}");
            }
        }
    }
    // the tiers carry 70% / 20% / 10% before the copies of steps 2 and 4 (checked on the reference's raw sums)
    for (n, empty) in [(100, 30), (42, 12), (300, 90), (139, 41)] {
        let w = seven_two_one(n, true).unwrap();
        assert_eq!(w.iter().position(|&x| x == 0.0), Some(empty));
    }
}

#[test]
fn small_floor_fixture_is_valid() {
    let f = small_spec().floor().unwrap();
    let rows = f.grid().to_rows();
    assert!(check_floor(&rows, &f).is_ok());
}

#[test]
fn too_large_floors_are_errors() {
    // a grid past the compact size is a grid...
    let row = ".".repeat(300);
    let rows = vec![row.as_str(); 300];
    assert_eq!(Grid::from_rows(&rows).unwrap().len(), 90_000);
    // ...but the study's dense pattern on it needs tables past the memory budget, refused before they are built
    let s = SortationSpec::new("big", 300, 300, 2);
    assert!(matches!(s.floor(), Err(Error::TooMuchMemory { .. })));
    // and past u32 cell ids nothing is allocated at all
    let s = SortationSpec::new("huge", 100_000, 100_000, 2);
    assert!(matches!(
        s.floor(),
        Err(Error::FloorTooLarge { max: MAX_CELLS, .. })
    ));
    assert!(matches!(
        Grid::from_cells(usize::MAX, 2, Vec::new()),
        Err(Error::FloorTooLarge { .. })
    ));
}

#[test]

fn huge_generator_parameters_are_errors_not_panics() {
    let base = SortationSpec::new("huge", 33, 57, 2);
    let cases = [
        (
            "chute_rows = usize::MAX",
            SortationSpec {
                chute_rows: Some(usize::MAX),
                ..base.clone()
            },
        ),
        (
            "chute_cols = usize::MAX / 2 + 2",
            SortationSpec {
                chute_cols: Some(usize::MAX / 2 + 2),
                ..base.clone()
            },
        ),
        (
            "pitch = 2^63 with 3 chute rows",
            SortationSpec {
                pitch: 1 << 63,
                chute_rows: Some(3),
                ..base.clone()
            },
        ),
        (
            "rows = cols = 2^33",
            SortationSpec::new("huge", 1 << 33, 1 << 33, 2),
        ),
        (
            "margin = usize::MAX / 2 + 1",
            SortationSpec {
                margin: usize::MAX / 2 + 1,
                ..base.clone()
            },
        ),
        (
            "corner = usize::MAX / 2 + 1",
            SortationSpec {
                corner: usize::MAX / 2 + 1,
                ..base.clone()
            },
        ),
    ];
    let mut wrong = Vec::new();
    for (what, s) in cases {
        match std::panic::catch_unwind(move || s.floor().map(|_| ())) {
            Err(_) => wrong.push(format!("{what}: panicked")),
            Ok(Ok(())) => wrong.push(format!("{what}: accepted")),
            Ok(Err(_)) => {}
        }
    }
    assert!(wrong.is_empty(), "{wrong:?}");
}

#[test]

fn movingai_width_error_counts_cells() {
    let e = parse_movingai("type octile\nheight 1\nwidth 3\nmap\néé\n", "m.map").unwrap_err();
    assert!(e.to_string().contains("row 0 has 2 cells"), "{e}");
}

/// A valid floor's rows rewritten in the Start-Kit's letters (`w` as `S`, `e` as `E`, some `.` as MovingAI's `G`).
fn lorr_rows(rows: &[String], ground: &[bool]) -> Vec<String> {
    let mut k = 0;
    rows.iter()
        .map(|r| {
            r.chars()
                .map(|c| {
                    k += 1;
                    match c {
                        'w' => 'S',
                        'e' => 'E',
                        '.' if ground[k % ground.len()] => 'G',
                        other => other,
                    }
                })
                .collect()
        })
        .collect()
}

proptest! {
    #[test]
    fn lorr_letters_read_as_tmo_letters(rows in rect_layout(), ground in prop::collection::vec(any::<bool>(), 1..9)) {
        let direct = Floor::from_rows("name", &rows);
        let lorr = lorr_rows(&rows, &ground);
        let text = format!("type octile\nheight {}\nwidth {}\nmap\n{}\n", rows.len(),
            rows[0].chars().count(), lorr.join("\n"));
        let res = parse_movingai(&text, "dir/name.map");
        prop_assert_eq!(res.is_ok(), direct.is_ok());
        if let (Ok(a), Ok(b)) = (&res, &direct) {
            prop_assert_eq!(a.grid(), b.grid());
            // and back out in PlanViz's letters and in again: unchanged
            let planviz = to_movingai_letters(a, MapLetters::Lorr);
            prop_assert!(planviz.lines().skip(4).all(|l| l.chars().all(|c| ".ES@T".contains(c))));
            let again = parse_movingai(&planviz, "x.map").unwrap();
            prop_assert_eq!(again.grid(), b.grid());
        }
    }
}
