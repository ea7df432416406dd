//! Every core area reports bad input as an error value (never a panic) whose message carries
//! the context: the file and line, or the field and the value.

mod common;

use std::path::Path;
use std::sync::Arc;

use hig_env::belief::{file, Belief, BeliefError, ModelError, SensorParams};
use hig_env::data::loaders::{atc, eth_ucy, implicit_crowds, load_path, read_text, thor, Format};
use hig_env::data::synthetic::{SyntheticConfig, SyntheticError};
use hig_env::data::DataError;
use hig_env::env::action::{decode_continuous, decode_discrete};
use hig_env::env::{EnvConfig, EnvError, EnvShared, PlanConfig, TrackingEnv};
use hig_env::gain::{GainError, GainKind};
use hig_env::planner::{Heatcube, Motion, Planner, PlannerError};
use hig_env::scene::SensingGrid;
use hig_env::{Scene, SceneError, Word};

fn msg<T: std::fmt::Debug, E: std::fmt::Display>(r: Result<T, E>) -> String {
    match r {
        Ok(v) => panic!("expected an error, got {v:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn scene_errors_name_the_scene_or_polygon() {
    let m = msg(Scene::builtin("mars"));
    assert!(m.contains("\"mars\"") && m.contains("atc, thor, sim3"), "{m}");
    let grid = SensingGrid {
        xs: vec![0.0],
        ys: vec![0.0],
        mask: vec![],
    };
    let m = msg(Scene::new("x", vec![[0.0, 0.0], [1.0, 0.0]], vec![], grid.clone()));
    assert!(m.starts_with("invalid polygon for boundary:"), "{m}");
    let square = vec![[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]];
    let ob = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
    let m = msg(Scene::new(
        "x",
        square.clone(),
        vec![(ob.clone(), [f64::NAN, 0.5])],
        grid.clone(),
    ));
    assert!(m.contains("obstacle 1") && m.contains("NaN"), "{m}");
    let m = msg(Scene::new(
        "x",
        square,
        vec![(ob.clone(), [0.5, 0.2]), (ob, [0.5, 0.6])],
        grid,
    ));
    assert!(m.contains("obstacles 1 and 2 are both at x = 0.5"), "{m}");
    let sim3 = Scene::builtin("sim3").unwrap();
    let m = msg(sim3.signature(&[[0.0, 0.0], [f64::INFINITY, 0.0]]));
    assert!(m.starts_with("invalid path:"), "{m}");
}

#[test]
fn word_errors_name_the_text() {
    let m = msg("(+1,x)".parse::<Word>());
    assert!(m.contains("(+1,x)"), "{m}");
    let m = msg("+1".parse::<Word>());
    assert!(m.contains("expected parentheses"), "{m}");
    let m = msg(Word::new(vec![2, 0]));
    assert!(m.contains("letter 0 is not allowed"), "{m}");
}

#[test]
fn every_loader_names_the_file_line_and_field() {
    let e = atc::parse_raw("day.csv", "1,2,3,4,5,6,7,8\n1,2,x,4,5,6,7,8\n").unwrap_err();
    assert_eq!((e.file(), e.line()), (Some("day.csv"), Some(2)));
    assert_eq!(
        e.to_string(),
        "day.csv: line 2: column 3 (x): \"x\" is not a finite number"
    );
    let e = atc::parse_1hz("hour.csv", "1351040400,1,2,3,4,5\n1351040401,1,2,3,4\n").unwrap_err();
    assert!(
        e.to_string().starts_with("hour.csv: line 2: 5 columns, expected 6"),
        "{e}"
    );
    let e = thor::parse("thor.csv", "0.0,30001,1.5,-2.0,1.1,0.5\n0.4,30001,1.9").unwrap_err();
    assert_eq!(
        e.to_string(),
        "thor.csv: line 2: truncated line (3 of 6 fields), and the file ends without a line break"
    );
    let e = eth_ucy::parse("eth.txt", "0\t1\t1.41\t5.68\n10\t1\tinf\t5.70\n").unwrap_err();
    assert_eq!(
        e.to_string(),
        "eth.txt: line 2: column 3 (x): \"inf\" is not a finite number"
    );
    let e = eth_ucy::parse("eth.txt", "").unwrap_err();
    assert_eq!(e.to_string(), "eth.txt: line 1: the file is empty (no data rows)");
    let e = implicit_crowds::parse_scenario("sc.txt", "-10 10\n-10 10\n3\n0 -9 0 9 0 1.3 0.25\n").unwrap_err();
    assert!(e.to_string().starts_with("sc.txt: line 4: file ends early"), "{e}");
    let e = implicit_crowds::parse_output("out.txt", "1,2,3,\n", implicit_crowds::DT).unwrap_err();
    assert!(
        e.to_string().starts_with("out.txt: line 1: coordinates = \"3 values\""),
        "{e}"
    );
    // A file of one format read as another says what it looks like.
    let e = thor::parse("x.csv", "1,2,3,4,5,6,7,8\n").unwrap_err();
    assert!(e.to_string().contains("this looks like an ATC raw day CSV"), "{e}");
}

#[test]
fn missing_and_unreadable_files() {
    let dir = tempfile::tempdir().unwrap();
    let absent = dir.path().join("absent.csv");
    let e = load_path(&absent, &[Format::Thor]).unwrap_err();
    assert!(matches!(e, DataError::NotFound { .. }), "{e:?}");
    assert!(e.to_string().ends_with("absent.csv: no such file or folder"), "{e}");
    // A folder where a file is expected is an I/O error naming the path.
    let e = read_text(dir.path()).unwrap_err();
    assert!(matches!(e, DataError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains(&dir.path().display().to_string()), "{e}");
    let bin = dir.path().join("bin.csv");
    std::fs::write(&bin, [0xffu8, 0xfe, 0x00, b'\n']).unwrap();
    let e = read_text(&bin).unwrap_err();
    assert!(e.to_string().contains("binary data (not UTF-8 text"), "{e}");
    assert_eq!(e.line(), Some(1));
}

#[test]
fn model_file_errors_name_the_file_and_what_is_wrong() {
    let model = common::synthetic_model(2, 1, 4, 0);
    let bytes = file::to_bytes(&model).unwrap();
    let p = Path::new("dir/m.model");
    let e = file::from_bytes(b"NOTAMODEL", p).unwrap_err();
    assert_eq!(
        e.to_string(),
        "dir/m.model is not a hig-env model file (bad magic header)"
    );
    let mut v = bytes.clone();
    v[8] = 9;
    let e = file::from_bytes(&v, p).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "model file dir/m.model has format version 9; this build reads version {}",
            file::FORMAT_VERSION
        )
    );
    let e = file::from_bytes(&bytes[..bytes.len() - 5], p).unwrap_err();
    assert!(
        matches!(e, ModelError::Truncated { .. }) && e.to_string().contains("is truncated"),
        "{e}"
    );
    let e = file::from_bytes(&bytes[..5], p).unwrap_err();
    assert!(matches!(e, ModelError::Truncated { .. }), "{e}");
    let mut v = bytes.clone();
    let n = v.len();
    v[n - 3] ^= 1;
    let e = file::from_bytes(&v, p).unwrap_err();
    assert_eq!(e.to_string(), "model file dir/m.model is corrupt: checksum mismatch");
    assert!(e.is_file_format());
    // A header announcing u64::MAX payload bytes is a truncated file (the expected size
    // saturates instead of overflowing).
    let mut v = bytes[..file::HEADER_LEN].to_vec();
    v[12..20].copy_from_slice(&u64::MAX.to_le_bytes());
    let e = file::from_bytes(&v, p).unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::Truncated {
                expected: u64::MAX,
                found: 24,
                ..
            }
        ),
        "{e:?}"
    );
    let dir = tempfile::tempdir().unwrap();
    let e = hig_env::belief::HomotopicModel::load(dir.path()).unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }) && !e.is_file_format(), "{e:?}");
}

#[test]
fn belief_errors_carry_the_values() {
    let model = Arc::new(common::synthetic_model(2, 1, 4, 0));
    let mut b = Belief::new(model);
    assert_eq!(
        b.update([0.0, 0.0], 4, None).unwrap_err(),
        BeliefError::TimeOutOfRange { t: 4, t_len: 4 }
    );
    let e = b.update([f64::NAN, 0.0], 1, None).unwrap_err();
    assert_eq!(e.to_string(), "robot is not finite: [NaN, 0.0]");
    let e = b.update([0.0, 0.0], 1, Some([0.0, f64::NEG_INFINITY])).unwrap_err();
    assert_eq!(e.to_string(), "measurement is not finite: [0.0, -inf]");
    b.update([0.0, 0.0], 2, None).unwrap();
    let e = b.update([0.0, 0.0], 1, None).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("measurement at time 1 arrives after one at time 2"),
        "{e}"
    );
    assert_eq!(
        b.marginal(9, 0).unwrap_err(),
        BeliefError::ComponentOutOfRange { c: 9, n: 2 }
    );
    assert_eq!(b.joint(0, 3).unwrap_err(), BeliefError::NoNextTime { t: 3, t_len: 4 });
}

#[test]
fn sensor_and_model_config_errors_name_the_field() {
    for (s, field) in [
        (
            SensorParams {
                range: -1.0,
                ..SensorParams::default()
            },
            "sensor.range = -1",
        ),
        (
            SensorParams {
                range: f64::NAN,
                ..SensorParams::default()
            },
            "sensor.range = NaN",
        ),
        (
            SensorParams {
                amplitude: 0.0,
                ..SensorParams::default()
            },
            "sensor.amplitude = 0",
        ),
        (
            SensorParams {
                sigma0_sq: -2.0,
                ..SensorParams::default()
            },
            "sensor.sigma0_sq = -2",
        ),
        (
            SensorParams {
                alpha: -0.5,
                ..SensorParams::default()
            },
            "sensor.alpha = -0.5",
        ),
    ] {
        let m = msg(s.validate());
        assert!(m.contains(field), "{m}");
        // The env refuses the same sensor, naming the field.
        let cfg = EnvConfig {
            sensor: s,
            ..EnvConfig::default()
        };
        let m = msg(cfg.validate());
        assert!(m.contains("invalid env config: sensor") && m.contains(field), "{m}");
    }
}

#[test]
fn gain_and_planner_errors_name_the_value() {
    let e = "entropy".parse::<GainKind>().unwrap_err();
    assert_eq!(
        e,
        GainError::UnknownKind {
            value: "entropy".into()
        }
    );
    assert_eq!(
        e.to_string(),
        "unknown gain kind \"entropy\"; expected one of \"homotopic\", \"metric\", \
         \"hybrid[:<weight>]\", \"gated[:<weight>]\", \"trajectory[:<mu>[:<cost>]]\""
    );
    let e = "gated:-1".parse::<GainKind>().unwrap_err();
    assert_eq!(e.to_string(), "gain weight must be a number in [0, 1e12], got -1");
    let cells = vec![[0.0, 0.0], [1.0, 0.0]];
    let e = Heatcube::new(3, 2, cells.clone(), vec![0.0, 1.0, f64::NAN, 0.5]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "heatcube value at time 4 (row 1), cell 0 is NaN; values must be finite and >= 0"
    );
    let e = Heatcube::new(3, 2, cells, vec![0.0; 3]).unwrap_err();
    assert!(
        matches!(
            e,
            PlannerError::HeatcubeShape {
                len: 3,
                expected: 4,
                ..
            }
        ),
        "{e:?}"
    );
    for speed in [-1.0, 0.0, f64::INFINITY] {
        let m = msg(Motion::new(speed, 1.0));
        assert_eq!(
            m,
            format!("invalid planner setting speed = {speed}: must be finite and > 0")
        );
    }
    let m = msg(Motion::new(1.0, -0.2));
    assert!(m.contains("dt = -0.2"), "{m}");
    let m = msg(Planner::from_name("astar"));
    assert_eq!(
        m,
        "unknown planner \"astar\"; known planners are \"mcts\", \"mcts-paper\" and \"exact\""
    );
    let m = msg(PlanConfig::new("kl", "mcts", 10, 0.8, 0));
    assert!(m.contains("gain = kl") && m.contains("unknown gain kind"), "{m}");
    let m = msg(PlanConfig::new("homotopic", "mcts", 10, 1.5, 0));
    assert!(m.contains("threshold"), "{m}");
}

#[test]
fn env_errors_name_the_action_or_field() {
    let m = msg(decode_discrete(18, 1.0));
    assert_eq!(m, "invalid action 18: discrete actions are 0..17");
    let m = msg(decode_continuous(&[0.0, f32::NAN, 0.0], 1.0));
    assert_eq!(
        m,
        "invalid action [0.0, NaN, 0.0]: component NaN is not a finite value in [-1, 1]"
    );
    let m = msg(decode_continuous(&[0.0, 1.0001, 0.0], 1.0));
    assert!(m.contains("component 1.0001 is not a finite value in [-1, 1]"), "{m}");
    for (cfg, want) in [
        (
            EnvConfig {
                measurement_cost: -1.0,
                ..EnvConfig::default()
            },
            "measurement_cost = -1",
        ),
        (
            EnvConfig {
                robot_speed: -2.0,
                ..EnvConfig::default()
            },
            "robot_speed = -2",
        ),
        (
            EnvConfig {
                robot_speed: 0.0,
                ..EnvConfig::default()
            },
            "robot_speed = 0",
        ),
        (
            EnvConfig {
                start_offset: [0.0, f64::NAN],
                ..EnvConfig::default()
            },
            "start_offset = NaN",
        ),
    ] {
        let m = msg(cfg.validate());
        assert!(m.starts_with("invalid env config: ") && m.contains(want), "{m}");
    }
    for (text, field) in [("kl", "reward_mode"), ("box", "action_mode")] {
        let m = if field == "reward_mode" {
            msg(hig_env::env::parse_reward_mode(text))
        } else {
            msg(text.parse::<hig_env::env::ActionMode>())
        };
        assert!(m.contains(&format!("{field} = \"{text}\"")), "{m}");
    }
    let model = Arc::new(common::synthetic_model(2, 1, 4, 0));
    let mut data = common::sim3_walks(10, 4, 1, 0);
    let sh = Arc::new(EnvShared::from_model(EnvConfig::default(), model.clone(), Arc::new(data.clone())).unwrap());
    let mut env = TrackingEnv::new(sh.clone());
    let mut obs = vec![0.0; sh.layout.len];
    assert_eq!(env.step(0, &[], &mut obs).unwrap_err(), EnvError::NotReset);
    let e = env.reset(0, Some(10), &mut obs).unwrap_err();
    assert_eq!(
        e.to_string(),
        "trajectory index 10 is out of range: the split has 10 trajectories"
    );
    let e = env.reset(0, None, &mut obs[..3]).unwrap_err();
    assert!(matches!(e, EnvError::BufferSize { got: 3, .. }), "{e:?}");
    // A split of another length or scene, or an empty one, is refused with the reason.
    data.trajectories[3].pop();
    let m = msg(EnvShared::from_model(
        EnvConfig::default(),
        model.clone(),
        Arc::new(data.clone()),
    ));
    assert!(m.contains("trajectory 3 has 3 points, the model has T = 4"), "{m}");
    data.trajectories.clear();
    data.class_of.clear();
    let m = msg(EnvShared::from_model(EnvConfig::default(), model, Arc::new(data)));
    assert!(m.contains("the split has no trajectory"), "{m}");
}

#[test]
fn synthetic_config_errors_name_the_field() {
    let e = SyntheticConfig::for_scene("mars").unwrap_err();
    assert!(matches!(e, SyntheticError::UnknownScene { .. }), "{e:?}");
    assert!(e.to_string().contains("\"mars\""), "{e}");
    let e = SyntheticConfig::for_scene("sim3")
        .unwrap()
        .with_walkers(0)
        .validate()
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid synthetic config: n_walkers = 0 (must be 1 ..= 1000000)"
    );
    let e = SyntheticConfig::for_scene("sim3")
        .unwrap()
        .with_walkers(2_000_000)
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("n_walkers = 2000000"), "{e}");
    let sim4 = Scene::builtin("sim4").unwrap();
    let cfg = SyntheticConfig::for_scene("sim3").unwrap().with_walkers(5);
    let e = hig_env::data::synthetic::generate(&sim4, &cfg, 0).unwrap_err();
    assert!(e.to_string().contains("sim3") && e.to_string().contains("sim4"), "{e}");
}

#[test]
fn scene_error_from_a_scenario_file_names_the_file() {
    // Two identical-x boxes of another width: the scene is built (rays moved apart) or the
    // error names the file. Either way no panic.
    let sc = implicit_crowds::parse_scenario(
        "sc.txt",
        "-10 10\n-10 10\n1\n0 -9 0 9 0 1.3 0.25\n2\n0 0 0 2 2\n1 0 5 2 2\n",
    )
    .unwrap();
    let scene = sc.to_scene("sc").unwrap();
    assert_eq!(scene.n_obstacles(), 2);
    let e = DataError::Scene {
        file: "sc.txt".into(),
        source: SceneError::InvalidPath("x".into()),
    };
    assert_eq!(e.to_string(), "sc.txt: invalid path: x");
}
