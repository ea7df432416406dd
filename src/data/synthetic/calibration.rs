//! Calibrated parameters of the built-in scenes.
//!
//! ATC and THÖR numbers were measured on the real data of the shared data folder with
//! `docs/scripts/calibrate_synthetic.py` (which prints the gate and route tables below):
//!
//! * ATC: the 1 Hz tracks of 2012-10-24 (`online-mod_1hz_20121024`, hours 9-15: all test
//!   splits and the hour-10 train split, 2315 persons), cleaned with the reference crop (cut at
//!   x = 13, keep x > -38, -11 < y < 15), at least 10 samples, both ends within 2 m of the scene
//!   boundary, net displacement > 10 m and path length > 10 m: 739 tracks.
//! * THÖR: `thor3_exp-3-run-2.csv` (2.5 Hz, Experiment 3 with three obstacles, 126 tracks),
//!   tracks with at least 10 samples and net displacement > 3 m: 97 tracks.
//!
//! Gates: each track end is projected onto the scene boundary; the arc-length coordinates are
//! grouped into clusters split at gaps of more than 1 m (ATC) / 0.6 m (THÖR), clusters longer
//! than 5 m (ATC) / 3 m (THÖR) are cut into equal pieces, and clusters with at least 5 (ATC) /
//! 3 (THÖR) ends become gates, spanning the 5-95 % range of their ends widened by 0.5 m /
//! 0.3 m. Routes: the number of real tracks per (reduced h-signature, entry gate, exit gate),
//! rows with at least 2 (ATC) / 1 (THÖR) tracks (599 of 739 ATC tracks, 91 of 97 THÖR tracks).
//! Class weights: the number of real tracks of each class (all clean tracks), for the classes
//! that have a route.
//!
//! Speeds, noise and clearances were then tuned until the synthetic tracks, cleaned the same
//! way, matched the real ones (see `docs/DATA.md` for the measured agreement).

use super::config::{Gate, Meander, OuNoise, Route, RouteChoice, SpeedModel, SyntheticConfig};
use super::SyntheticError;
use crate::{Point, Word};

/// ATC class weights: real tracks per class (classes that have a route), 719 tracks.
const ATC_CLASSES: [(&str, u32); 23] = [
    ("()", 297),
    ("(-5)", 71),
    ("(-5,-4,-2)", 50),
    ("(-5,-4)", 37),
    ("(+5)", 34),
    ("(-2)", 34),
    ("(+1,+2)", 29),
    ("(+4,+5)", 25),
    ("(+2,+4,+5)", 20),
    ("(+1,+2,+4,+5)", 19),
    ("(-5,-4,-2,-1)", 16),
    ("(+2)", 15),
    ("(+2,+3)", 14),
    ("(+1,+2,+3)", 12),
    ("(+4)", 10),
    ("(-2,-1)", 10),
    ("(-4,-2)", 7),
    ("(-4)", 6),
    ("(-5,-4,-3)", 5),
    ("(-1)", 2),
    ("(-3,-2)", 2),
    ("(-4,-2,-1)", 2),
    ("(-5,-4,-3,-2)", 2),
];

/// ATC gates (boundary stretches `a -> b`), from `calibrate_synthetic.py`.
const ATC_GATES: [[Point; 2]; 30] = [
    [[-6.49, 14.45], [-7.48, 13.15]],     // 0: 12 end points
    [[-8.70, 12.43], [-7.49, 9.62]],      // 1: 42 end points
    [[-7.60, 9.69], [-4.55, 9.16]],       // 2: 10 end points
    [[-3.40, 10.25], [0.41, 11.24]],      // 3: 32 end points
    [[-0.11, 11.57], [2.96, 8.31]],       // 4: 74 end points
    [[2.89, 8.41], [6.43, 5.70]],         // 5: 89 end points
    [[5.93, 6.07], [9.37, 2.96]],         // 6: 142 end points
    [[12.19, -3.55], [13.88, -6.18]],     // 7: 91 end points
    [[13.56, -5.44], [13.29, -9.11]],     // 8: 414 end points
    [[4.88, -2.43], [1.92, -2.33]],       // 9: 13 end points
    [[2.21, -2.16], [-0.27, -3.82]],      // 10: 11 end points
    [[-3.37, -5.98], [-7.06, -8.40]],     // 11: 21 end points
    [[-7.26, -9.08], [-9.56, -11.15]],    // 12: 13 end points
    [[-10.42, -11.32], [-14.15, -11.36]], // 13: 29 end points
    [[-13.98, -11.35], [-17.15, -11.24]], // 14: 21 end points
    [[-18.85, -10.74], [-20.18, -9.83]],  // 15: 6 end points
    [[-20.30, -9.72], [-20.72, -8.70]],   // 16: 5 end points
    [[-21.06, -7.15], [-21.91, -5.55]],   // 17: 14 end points
    [[-23.60, -0.67], [-26.02, 0.20]],    // 18: 5 end points
    [[-26.17, 0.19], [-28.36, -1.16]],    // 19: 5 end points
    [[-34.88, -5.19], [-35.73, -5.12]],   // 20: 6 end points
    [[-37.12, -4.35], [-36.89, -1.59]],   // 21: 141 end points
    [[-36.95, -1.67], [-34.81, 0.02]],    // 22: 50 end points
    [[-32.17, 2.73], [-28.59, 5.70]],     // 23: 21 end points
    [[-27.14, 6.45], [-24.59, 7.58]],     // 24: 9 end points
    [[-22.73, 8.79], [-20.81, 10.72]],    // 25: 11 end points
    [[-21.76, 13.29], [-19.92, 14.20]],   // 26: 26 end points
    [[-18.05, 13.44], [-14.66, 15.40]],   // 27: 62 end points
    [[-14.98, 15.31], [-11.27, 15.20]],   // 28: 44 end points
    [[-11.96, 15.24], [-8.17, 15.39]],    // 29: 35 end points
];

/// ATC route table: (reduced h-signature, entry gate, exit gate, number of real tracks).
const ATC_ROUTES: [(&str, usize, usize, u32); 83] = [
    ("()", 8, 6, 103),
    ("()", 8, 5, 62),
    ("(-5,-4,-2)", 8, 21, 36),
    ("(-5)", 8, 4, 32),
    ("(-5)", 8, 3, 20),
    ("()", 7, 6, 15),
    ("()", 6, 8, 12),
    ("()", 7, 5, 11),
    ("(+4,+5)", 1, 8, 11),
    ("(-5,-4)", 8, 28, 11),
    ("(-5,-4)", 8, 29, 11),
    ("(+5)", 4, 8, 10),
    ("(-5,-4,-2,-1)", 8, 21, 10),
    ("()", 14, 27, 9),
    ("(+5)", 4, 7, 9),
    ("(-2)", 1, 21, 9),
    ("()", 6, 7, 8),
    ("()", 11, 17, 8),
    ("(+1,+2)", 22, 27, 8),
    ("(+4)", 13, 4, 7),
    ("(-2)", 27, 21, 7),
    ("(-2,-1)", 27, 21, 7),
    ("(-5,-4)", 8, 26, 7),
    ("(+1,+2)", 21, 27, 6),
    ("(+1,+2)", 22, 28, 6),
    ("(+5)", 5, 7, 6),
    ("()", 1, 14, 5),
    ("(+1,+2,+3)", 21, 29, 5),
    ("(+1,+2,+4,+5)", 22, 7, 5),
    ("(-2)", 25, 21, 5),
    ("(-5)", 8, 0, 5),
    ("(-5,-4,-2,-1)", 8, 23, 5),
    ("()", 1, 13, 4),
    ("()", 13, 27, 4),
    ("()", 13, 29, 4),
    ("(+1,+2,+4,+5)", 21, 8, 4),
    ("(+1,+2,+4,+5)", 22, 8, 4),
    ("(+2,+4,+5)", 21, 8, 4),
    ("(+4,+5)", 1, 7, 4),
    ("(-5)", 7, 4, 4),
    ("(-5,-4,-2)", 8, 26, 4),
    ("(+1,+2,+3)", 21, 28, 3),
    ("(+1,+2,+4,+5)", 21, 7, 3),
    ("(+2,+3)", 24, 28, 3),
    ("(+2,+4,+5)", 22, 8, 3),
    ("(+4,+5)", 27, 8, 3),
    ("(-4,-2)", 3, 21, 3),
    ("(-5)", 8, 2, 3),
    ("(-5,-4,-2)", 7, 21, 3),
    ("()", 5, 7, 2),
    ("()", 5, 8, 2),
    ("()", 8, 9, 2),
    ("()", 8, 17, 2),
    ("()", 10, 8, 2),
    ("()", 11, 4, 2),
    ("()", 12, 17, 2),
    ("()", 13, 28, 2),
    ("()", 15, 8, 2),
    ("(+1,+2)", 22, 26, 2),
    ("(+1,+2,+3)", 22, 28, 2),
    ("(+2)", 22, 27, 2),
    ("(+2,+3)", 22, 28, 2),
    ("(+2,+3)", 23, 29, 2),
    ("(+2,+4,+5)", 19, 7, 2),
    ("(+2,+4,+5)", 21, 7, 2),
    ("(+2,+4,+5)", 22, 7, 2),
    ("(+2,+4,+5)", 24, 8, 2),
    ("(+4,+5)", 27, 7, 2),
    ("(+5)", 5, 8, 2),
    ("(-1)", 23, 21, 2),
    ("(-2,-1)", 25, 21, 2),
    ("(-3,-2)", 1, 26, 2),
    ("(-4)", 3, 13, 2),
    ("(-4,-2)", 8, 21, 2),
    ("(-4,-2)", 9, 21, 2),
    ("(-4,-2,-1)", 3, 21, 2),
    ("(-5)", 6, 12, 2),
    ("(-5)", 8, 17, 2),
    ("(-5,-4)", 7, 29, 2),
    ("(-5,-4)", 8, 1, 2),
    ("(-5,-4,-3)", 8, 27, 2),
    ("(-5,-4,-3)", 8, 28, 2),
    ("(-5,-4,-3,-2)", 8, 26, 2),
];

/// THÖR class weights: real tracks per class (classes that have a route), 97 tracks.
const THOR_CLASSES: [(&str, u32); 12] = [
    ("()", 42),
    ("(+3)", 12),
    ("(+1,+2,+3)", 10),
    ("(-3)", 10),
    ("(+1)", 6),
    ("(-1)", 5),
    ("(+2,+3)", 4),
    ("(+2)", 3),
    ("(-3,-2)", 2),
    ("(+1,+2)", 1),
    ("(-2)", 1),
    ("(-3,-2,-1)", 1),
];

/// THÖR gates (boundary stretches `a -> b`), from `calibrate_synthetic.py`.
#[allow(clippy::approx_constant)] // measured coordinates (3.14 m is not pi)
const THOR_GATES: [[Point; 2]; 11] = [
    [[3.50, 7.56], [4.43, 8.24]],     // 0: 24 end points
    [[5.00, 8.05], [5.93, 7.01]],     // 1: 11 end points
    [[7.03, 5.78], [7.68, 5.05]],     // 2: 11 end points
    [[5.15, 1.11], [4.80, 1.07]],     // 3: 22 end points
    [[3.21, -1.81], [2.99, -2.42]],   // 4: 13 end points
    [[2.17, -3.46], [1.33, -3.71]],   // 5: 8 end points
    [[0.69, -3.77], [0.05, -3.92]],   // 6: 28 end points
    [[-2.36, -5.95], [-3.24, -6.69]], // 7: 21 end points
    [[-5.06, -6.54], [-6.30, -5.09]], // 8: 16 end points
    [[-6.06, -2.47], [-5.87, -1.92]], // 9: 9 end points
    [[-1.61, 3.14], [0.74, 5.17]],    // 10: 25 end points
];

/// THÖR route table: (reduced h-signature, entry gate, exit gate, number of real tracks).
const THOR_ROUTES: [(&str, usize, usize, u32); 51] = [
    ("()", 6, 7, 10),
    ("(-3)", 0, 10, 7),
    ("(+1,+2,+3)", 8, 1, 5),
    ("()", 3, 7, 4),
    ("()", 2, 6, 3),
    ("()", 3, 4, 3),
    ("()", 3, 5, 3),
    ("()", 3, 6, 3),
    ("(+3)", 10, 0, 3),
    ("()", 2, 5, 2),
    ("()", 2, 7, 2),
    ("()", 10, 4, 2),
    ("(+1,+2,+3)", 9, 0, 2),
    ("(+2)", 10, 4, 2),
    ("(+2,+3)", 6, 0, 2),
    ("(+3)", 4, 0, 2),
    ("(-1)", 3, 9, 2),
    ("()", 2, 8, 1),
    ("()", 4, 0, 1),
    ("()", 4, 3, 1),
    ("()", 6, 8, 1),
    ("()", 7, 6, 1),
    ("()", 8, 3, 1),
    ("()", 8, 6, 1),
    ("()", 9, 6, 1),
    ("(+1)", 7, 3, 1),
    ("(+1)", 8, 3, 1),
    ("(+1)", 8, 10, 1),
    ("(+1)", 9, 5, 1),
    ("(+1)", 9, 10, 1),
    ("(+1,+2)", 9, 3, 1),
    ("(+1,+2,+3)", 7, 0, 1),
    ("(+1,+2,+3)", 7, 1, 1),
    ("(+1,+2,+3)", 8, 0, 1),
    ("(+2)", 4, 1, 1),
    ("(+2,+3)", 6, 1, 1),
    ("(+2,+3)", 10, 0, 1),
    ("(+3)", 2, 0, 1),
    ("(+3)", 6, 1, 1),
    ("(+3)", 10, 2, 1),
    ("(+3)", 10, 3, 1),
    ("(-1)", 3, 8, 1),
    ("(-1)", 5, 8, 1),
    ("(-1)", 10, 9, 1),
    ("(-2)", 4, 10, 1),
    ("(-3)", 0, 5, 1),
    ("(-3)", 0, 6, 1),
    ("(-3)", 1, 6, 1),
    ("(-3,-2)", 0, 10, 1),
    ("(-3,-2)", 2, 10, 1),
    ("(-3,-2,-1)", 1, 8, 1),
];

fn gates(list: &[[Point; 2]]) -> Vec<Gate> {
    list.iter().map(|&[a, b]| Gate { a, b }).collect()
}

fn word(w: &str) -> Word {
    w.parse::<Word>().expect("calibrated words are well formed")
}

fn weights(list: &[(&str, u32)]) -> Vec<(Word, f64)> {
    list.iter().map(|&(w, n)| (word(w), n as f64)).collect()
}

fn table(list: &[(&str, usize, usize, u32)]) -> Vec<Route> {
    list.iter()
        .map(|&(w, from, to, n)| Route {
            word: word(w),
            from,
            to,
            weight: n as f64,
        })
        .collect()
}

fn atc() -> SyntheticConfig {
    SyntheticConfig {
        scene: "atc".into(),
        // 13 classes x 120 tracks (100 train + 20 test): the floor below aims at 180 per class.
        n_walkers: 4400,
        // The real data is sampled at 1 Hz.
        dt: 1.0,
        sim_dt: 0.2,
        gates: gates(&ATC_GATES),
        gate_depth: [0.3, 1.0],
        routes: RouteChoice::Table {
            routes: table(&ATC_ROUTES),
            class_weights: weights(&ATC_CLASSES),
            floor: 0.045,
            floor_classes: 13,
        },
        // Real: mean per-track speed (path length / duration) 1.148 m/s, std 0.277 m/s.
        speed: SpeedModel {
            mean: 1.2,
            std: 0.22,
            min: 0.6,
            max: 1.8,
        },
        heading: OuNoise { sigma: 0.2, tau: 1.0 },
        pace: OuNoise { sigma: 0.08, tau: 5.0 },
        clearance: 0.5,
        wall_clearance: 0.4,
        spread: 2.0,
        meander: Meander {
            amplitude: 0.6,
            spread: 0.4,
            wavelength: [8.0, 25.0],
        },
        min_straightness: 0.6,
        max_detour: 0.3,
        arrival_rate: 0.4,
        radius: 0.25,
        chunk_walkers: 100,
    }
}

fn thor() -> SyntheticConfig {
    SyntheticConfig {
        scene: "thor".into(),
        // 6 classes x 60 tracks (48 train + 12 test): the floor below aims at 112 per class
        // (about a quarter of the (+2,+3) routes end up in a neighbouring class).
        n_walkers: 1500,
        // The real data is sampled at 2.5 Hz.
        dt: 0.4,
        sim_dt: 0.2,
        gates: gates(&THOR_GATES),
        // Real track ends lie a median 1.1 m from the boundary (goals stand off the walls).
        gate_depth: [0.4, 1.6],
        routes: RouteChoice::Table {
            routes: table(&THOR_ROUTES),
            class_weights: weights(&THOR_CLASSES),
            floor: 0.075,
            floor_classes: 6,
        },
        // Real: mean per-track speed 0.967 m/s, std 0.148 m/s.
        speed: SpeedModel {
            mean: 1.0,
            std: 0.15,
            min: 0.6,
            max: 1.5,
        },
        heading: OuNoise { sigma: 0.22, tau: 1.0 },
        pace: OuNoise { sigma: 0.06, tau: 4.0 },
        clearance: 0.45,
        wall_clearance: 0.4,
        spread: 0.6,
        meander: Meander {
            amplitude: 0.3,
            spread: 0.4,
            wavelength: [4.0, 12.0],
        },
        min_straightness: 0.6,
        max_detour: 0.3,
        arrival_rate: 0.3,
        radius: 0.25,
        chunk_walkers: 50,
    }
}

/// Simulated scenes, after the Implicit-Crowds scenario generator: walkers enter on the left
/// edge (x = -10, y uniform in [-6, 6]) and leave on the right edge (x = 10, y uniform in
/// [-8, 8]); the route is the logit choice among the shortest paths of the homotopy classes.
fn sim(name: &str, n_walkers: usize) -> SyntheticConfig {
    SyntheticConfig {
        scene: name.into(),
        n_walkers,
        dt: 0.2,
        sim_dt: 0.2,
        gates: vec![
            Gate {
                a: [-10.0, -6.0],
                b: [-10.0, 6.0],
            },
            Gate {
                a: [10.0, -8.0],
                b: [10.0, 8.0],
            },
        ],
        gate_depth: [0.1, 0.3],
        routes: RouteChoice::Logit {
            entries: vec![(0, 1.0)],
            exits: vec![(1, 1.0)],
            temperature: 1.5,
            slack: 5.0,
            class_weights: vec![],
        },
        // The Implicit-Crowds scenarios use 1.0 m/s for every agent; here it varies per walker.
        speed: SpeedModel {
            mean: 1.05,
            std: 0.12,
            min: 0.8,
            max: 1.4,
        },
        heading: OuNoise { sigma: 0.08, tau: 3.0 },
        pace: OuNoise { sigma: 0.05, tau: 5.0 },
        clearance: 0.6,
        wall_clearance: 0.3,
        spread: 0.8,
        meander: Meander {
            amplitude: 0.4,
            spread: 0.5,
            wavelength: [6.0, 20.0],
        },
        min_straightness: 0.6,
        max_detour: 0.3,
        arrival_rate: 0.5,
        radius: 0.25,
        chunk_walkers: 100,
    }
}

/// Names of the scenes with a calibrated config: every built-in scene.
pub(crate) const SCENES: [&str; 7] = crate::scene::BUILTIN_SCENES;

impl SyntheticConfig {
    /// The calibrated config of a built-in scene (`atc`, `thor`, `sim3` .. `sim7`).
    pub fn for_scene(name: &str) -> Result<SyntheticConfig, SyntheticError> {
        config_for(name)
    }
}

pub(crate) fn config_for(name: &str) -> Result<SyntheticConfig, SyntheticError> {
    Ok(match name {
        "atc" => atc(),
        "thor" => thor(),
        "sim3" => sim(name, 800),
        "sim4" => sim(name, 1500),
        "sim5" => sim(name, 1800),
        "sim6" => sim(name, 2400),
        "sim7" => sim(name, 2800),
        _ => {
            return Err(SyntheticError::UnknownScene {
                name: name.to_string(),
                known: SCENES.join(", "),
            })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_config_is_valid() {
        for name in SCENES {
            let cfg = config_for(name).unwrap();
            cfg.validate().unwrap();
            assert_eq!(cfg.scene, name);
        }
        assert!(matches!(config_for("mars"), Err(SyntheticError::UnknownScene { .. })));
    }
}
