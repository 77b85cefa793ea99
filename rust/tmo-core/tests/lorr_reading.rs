//! Properties of the LoRR reading (`tmo_core::lorr`): a floor written in the Start-Kit's letters reads back as the
//! same floor once its chutes are named; the rule "every obstacle next to an endpoint" finds exactly those
//! obstacles; the reading never panics and never speaks tmo's letters; and a 140 x 500 hall drawn in the
//! Start-Kit's letters loads and simulates.

use proptest::prelude::*;
use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::lorr::{self, ChuteCell, Chutes, LorrReading, WorkstationLetter};
use tmo_core::map_io::{to_movingai_letters, MapLetters};
use tmo_core::sim::SimOptions;
use tmo_core::{generator, Error, ErrorKind, Floor, Problem, SimConfig};

/// Rectangular layouts in tmo's letters, many of them floors.
fn tmo_layout() -> impl Strategy<Value = Vec<String>> {
    (2usize..7, 2usize..9).prop_flat_map(|(r, c)| {
        prop::collection::vec(
            prop::collection::vec(
                prop_oneof![5 => Just('.'), 4 => Just('e'), 2 => Just('w'), 2 => Just('@'), 1 => Just('T')],
                c,
            )
            .prop_map(|row| row.into_iter().collect::<String>()),
            r,
        )
    })
}

/// Rows in the Start-Kit's letters with now and then a letter it does not know.
fn lorr_rows() -> impl Strategy<Value = Vec<String>> {
    (1usize..6, 1usize..8).prop_flat_map(|(r, c)| {
        prop::collection::vec(
            prop::collection::vec(
                prop_oneof![
                    5 => Just('.'),
                    3 => Just('E'),
                    2 => Just('S'),
                    2 => Just('@'),
                    1 => Just('T'),
                    1 => prop::sample::select(vec!['e', 'w', 'x', ' ']),
                ],
                c,
            )
            .prop_map(|row| row.into_iter().collect::<String>()),
            r,
        )
    })
}

/// The grid rows of a `.map` text.
fn map_rows(text: &str) -> Vec<String> {
    text.split_once("map\n")
        .unwrap()
        .1
        .lines()
        .map(String::from)
        .collect()
}

/// The obstacle cells (`@` or `T`) of a tmo layout beside an `e` cell, ascending.
fn obstacles_beside_e(rows: &[String]) -> Vec<u32> {
    let cols = rows[0].len();
    let cells: Vec<char> = rows.iter().flat_map(|r| r.chars()).collect();
    (0..cells.len())
        .filter(|&id| matches!(cells[id], '@' | 'T'))
        .filter(|&id| {
            let (r, c) = (id / cols, id % cols);
            let mut nb = Vec::new();
            if c + 1 < cols {
                nb.push(id + 1);
            }
            if c > 0 {
                nb.push(id - 1);
            }
            if r > 0 {
                nb.push(id - cols);
            }
            if id + cols < cells.len() {
                nb.push(id + cols);
            }
            nb.iter().any(|&n| cells[n] == 'e')
        })
        .map(|id| id as u32)
        .collect()
}

fn listed(floor: &Floor) -> LorrReading {
    LorrReading {
        chutes: Chutes::Listed(
            floor
                .chutes()
                .iter()
                .map(|&c| ChuteCell::Id(c.into()))
                .collect(),
        ),
        workstations: WorkstationLetter::S,
    }
}

proptest! {
    #[test]
    fn a_floor_written_for_planviz_reads_back_with_its_chutes_named(rows in tmo_layout()) {
        let Ok(floor) = Floor::from_rows("f", &rows) else { return Ok(()) };
        let text = to_movingai_letters(&floor, MapLetters::Lorr);
        let back = lorr::parse_movingai(&text, "f.map", &listed(&floor)).unwrap();
        prop_assert_eq!(back.grid(), floor.grid());
        // the same chutes given as (row, column) pairs
        let pairs = LorrReading {
            chutes: Chutes::Listed(
                floor.chutes().iter().map(|&c| {
                    let (r, col) = floor.grid().coords(c);
                    ChuteCell::RowCol(r as u64, col as u64)
                }).collect(),
            ),
            workstations: WorkstationLetter::S,
        };
        let by_pairs = lorr::parse_movingai(&text, "f.map", &pairs).unwrap();
        prop_assert_eq!(by_pairs.grid(), floor.grid());
        // with the roles of S and E swapped in the file, workstation letter E reads the same floor
        let swapped: Vec<String> = map_rows(&text)
            .iter()
            .map(|r| r.chars().map(|c| match c { 'S' => 'E', 'E' => 'S', o => o }).collect())
            .collect();
        let e_reading = LorrReading { workstations: WorkstationLetter::E, ..listed(&floor) };
        let by_e = lorr::from_rows("f", &swapped, &e_reading, "f.map").unwrap();
        prop_assert_eq!(by_e.grid(), floor.grid());
    }

    #[test]
    fn the_rule_finds_every_obstacle_beside_an_endpoint(rows in tmo_layout()) {
        let Ok(floor) = Floor::from_rows("f", &rows) else { return Ok(()) };
        let text = to_movingai_letters(&floor, MapLetters::Lorr);
        let by_rule = lorr::parse_movingai(&text, "f.map", &LorrReading::default()).unwrap();
        let want = obstacles_beside_e(&rows);
        prop_assert_eq!(by_rule.chutes(), want.as_slice());
        // every chute of tmo's reading is among them
        prop_assert!(floor.chutes().iter().all(|c| want.contains(c)));
    }

    #[test]
    fn the_reading_never_panics_and_speaks_the_maps_letters(rows in lorr_rows(), swap in any::<bool>()) {
        let letters = if swap { WorkstationLetter::E } else { WorkstationLetter::S };
        for chutes in [Chutes::ObstaclesNextToEndpoints, Chutes::Listed(vec![ChuteCell::Id(0), ChuteCell::RowCol(1, 1)])] {
            let reading = LorrReading { chutes, workstations: letters };
            match lorr::from_rows("m", &rows, &reading, "m.map") {
                Ok(f) => {
                    // a floor read is in tmo's letters, its chutes where the map has obstacles
                    let cells: Vec<char> = rows.iter().flat_map(|r| r.chars()).collect();
                    prop_assert!(f.chutes().iter().all(|&c| matches!(cells[c as usize], '@' | 'T')));
                    prop_assert!(f.grid().to_rows().iter().all(|r| r.chars().all(|c| ".ew@T".contains(c))));
                }
                Err(e) => {
                    prop_assert_eq!(e.kind(), ErrorKind::Floor);
                    if let Error::FloorFormat { source_name, message } = &e {
                        prop_assert!(source_name.contains("LoRR reading"));
                        prop_assert!(!message.contains("'w'") || message.contains("unknown letter 'w'"));
                        prop_assert!(!message.contains("'e'") || message.contains("unknown letter 'e'"));
                    }
                }
            }
        }
    }
}

/// A 140 x 500 hall drawn in the Start-Kit's letters: workstations `S` along the left and right walls, a band of
/// 24 chutes `@` with endpoints `E` around them, wall blocks `T` in the corners and shelves `@` without endpoints.
fn hall_140_500() -> Vec<String> {
    let (rows, cols) = (140, 500);
    let mut g = vec![vec!['.'; cols]; rows];
    for r in (4..rows - 4).step_by(6) {
        g[r][0] = 'S';
        g[r][cols - 1] = 'S';
    }
    for (i, c) in (40..cols - 40).step_by(18).take(24).enumerate() {
        let r = if i % 2 == 0 { 60 } else { 80 };
        g[r][c] = '@';
        for (dr, dc) in [(0, 1), (0, -1), (1, 0), (-1, 0)] {
            g[(r as i64 + dr) as usize][(c as i64 + dc) as usize] = 'E';
        }
    }
    for (r, c) in [(0, 0), (0, cols - 2), (rows - 2, 0), (rows - 2, cols - 2)] {
        for (dr, dc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            g[r + dr][c + dc] = 'T';
        }
    }
    for c in (100..400).step_by(50) {
        g[20][c] = '@';
        g[120][c] = '@';
    }
    g.into_iter().map(|r| r.into_iter().collect()).collect()
}

#[test]
fn a_140_by_500_start_kit_hall_loads_and_simulates() {
    let rows = hall_140_500();
    let text = format!(
        "type octile\nheight 140\nwidth 500\nmap\n{}\n",
        rows.join("\n")
    );
    let floor = lorr::parse_movingai(&text, "hall.map", &LorrReading::default()).unwrap();
    assert_eq!(
        (floor.rows(), floor.cols(), floor.n_chutes()),
        (140, 500, 24)
    );
    assert_eq!(floor.workstations().len(), 2 * 22);
    assert!(!floor.is_compact());
    // the shelves without endpoints stay obstacles, read as tmo's 'T'
    assert_eq!(floor.grid().to_rows()[20].matches('T').count(), 6);
    // few chutes keep the tables small: 44 workstations and 96 endpoints over 70,000 cells
    assert_eq!(floor.targets().len(), 44 + 96);
    let floor = std::sync::Arc::new(floor);
    let problem = Problem::new(floor.clone(), 8, 400, 60, None, SimConfig::default()).unwrap();
    let theta: Vec<i64> = (0..24).map(|i| i % 8).collect();
    let opts = BatchOptions {
        n_sims: 2,
        sim: SimOptions {
            check_plan: true,
            ..SimOptions::default()
        },
        ..Default::default()
    };
    let res = evaluate_batch(&problem, &theta, &opts).unwrap();
    assert!(res.outcomes.iter().all(|o| o.pickups > 0));
    // the same hall in tmo's reading (its '@' shelves beside nothing would be chutes without endpoint) is refused
    let tmo = tmo_core::map_io::parse_movingai(&text, "hall.map").unwrap_err();
    assert!(matches!(tmo, Error::ChuteWithoutEndpoint { .. }), "{tmo}");
}

#[test]
fn the_workstation_letter_gives_the_other_letter_to_the_endpoints() {
    let s = WorkstationLetter::S;
    assert_eq!((s.workstation(), s.endpoint()), ('S', 'E'));
    let e = WorkstationLetter::E;
    assert_eq!((e.workstation(), e.endpoint()), ('E', 'S'));
    assert_eq!(WorkstationLetter::default(), s);
}

#[test]
fn a_study_floor_written_for_planviz_reads_back_the_lorr_way() {
    let floor = generator::study_floor(2).unwrap();
    let text = to_movingai_letters(&floor, MapLetters::Lorr);
    let back = lorr::parse_movingai(&text, "sortation_33_57.map", &LorrReading::default()).unwrap();
    assert_eq!(back.grid(), floor.grid());
    assert_eq!(back.chutes(), floor.chutes());
}
