//! The table of every user-facing parameter (docs/DESIGN.md section 2.3): name, type, default,
//! check and a one-line doc, in one place.
//!
//! The defaults are read from the configuration types that own them ([`EnvConfig::default`],
//! [`crate::planner::DEFAULT_ITERATIONS`], ...), so a default has one home in the source. The
//! Python package exports the table as `hig_env.params.PARAMETERS`; its envs, `EnvSettings`,
//! both command lines, the planning calls and the env docstring's argument table read it, and
//! every argument they take is checked here ([`check`]).

use std::fmt::Write as _;
use std::sync::LazyLock;

use crate::data::{Resampling, DEFAULT_TEST_FRACTION, DEFAULT_T_LEN};
use crate::env::multi::{RewardSharing, DEFAULT_ROBOTS, DEFAULT_TARGETS, KEEP_FLOOR, LATER_ROBOT_FLOOR, UNSEEN_WEIGHT};
use crate::env::{ActionMode, ClassView, EnvConfig};
use crate::gain::GainKind;
use crate::planner::{DEFAULT_ITERATIONS, DEFAULT_THRESHOLD};
use crate::scene::BUILTIN_SCENES;

/// What a parameter accepts.
#[derive(Debug, Clone, PartialEq)]
pub enum Check {
    /// `True` or `False`.
    Bool,
    /// An integer in `[min, max]`.
    Int {
        /// Smallest accepted value.
        min: i64,
        /// Largest accepted value (`i64::MAX`: none).
        max: i64,
    },
    /// A finite number in `[min, max]`.
    Float {
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value (`f64::INFINITY`: none).
        max: f64,
    },
    /// One of the listed strings.
    Choice(&'static [&'static str]),
    /// One of the listed strings or None.
    OptionalChoice(&'static [&'static str]),
    /// A built-in scene name in any case; the value is its lower-case name.
    Scene,
    /// A gain kind as [`GainKind`] parses it (`"hybrid:0.3"`, `"trajectory:2:0.05"`, ...).
    Gain,
    /// A folder or file path, or None.
    Path,
    /// Mixture components per class: an integer `>= 1`, `"auto"` or `"paper"`.
    Components,
    /// Covariance regularisation: a finite number `>= 0` or `"auto"`.
    RegCovar,
    /// A seed: an integer in `[0, 2^64 - 1]`.
    Seed,
    /// An integer `>= min`, or None.
    OptionalInt {
        /// Smallest accepted value.
        min: i64,
    },
    /// An integer `>= min`, or `"scene"` (the scene's own default).
    IntOrScene {
        /// Smallest accepted value.
        min: i64,
    },
    /// A per-class cap: an integer `>= 1`, None (no cap) or `"scene"` (the scene's cap).
    Cap,
    /// A finite number in `[0, 1)`.
    Fraction,
    /// A cache: True (the default folder), False (none) or a folder path.
    Cache,
}

/// A parameter value: a default, or a checked argument.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Python's None.
    None,
    /// A bool.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// An integer above the `i64` range (a seed).
    UInt(u64),
    /// A float.
    Float(f64),
    /// A string.
    Str(String),
}

/// An argument as it arrives from a caller, before its check.
#[derive(Debug, Clone, PartialEq)]
pub enum Input<'a> {
    /// None.
    None,
    /// A bool.
    Bool(bool),
    /// An integer in the `i64` range.
    Int(i64),
    /// An integer above the `i64` range that fits a `u64`.
    UInt(u64),
    /// An integer outside the `u64` and `i64` ranges, with its nearest float (None: beyond the
    /// float range).
    BigInt(Option<f64>),
    /// A float.
    Float(f64),
    /// A string.
    Str(&'a str),
    /// Anything else (bytes, containers, objects).
    Other,
}

/// Which public calls take a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// The single, vector and multi-robot env constructors (and `EnvSettings`).
    Env,
    /// The multi-robot env only.
    Multi,
    /// The planning calls: the MCTS policy, `TrackingCore.plan`, the experiment and the bench.
    Planner,
    /// The experiment and the bench (what they evaluate on).
    Evaluation,
    /// The dataset calls: `datasets.load`, `load_splits`, `load_implicit_crowds` and
    /// `synthetic.generate`.
    Dataset,
    /// The baseline policies of `hig_env.policies`.
    Policy,
}

impl Scope {
    /// The scope's name in the Python table.
    pub fn name(self) -> &'static str {
        match self {
            Scope::Env => "env",
            Scope::Multi => "multi",
            Scope::Planner => "planner",
            Scope::Evaluation => "evaluation",
            Scope::Dataset => "dataset",
            Scope::Policy => "policy",
        }
    }
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The keyword argument's name.
    pub name: &'static str,
    /// What it accepts.
    pub check: Check,
    /// Its default.
    pub default: Value,
    /// The calls that take it.
    pub scopes: &'static [Scope],
    /// One line of documentation.
    pub doc: &'static str,
}

/// A rejected argument: `"{name} {wanted}, got {value}{detail}"` is the message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// The name is not in the table.
    #[error("unknown parameter {name:?}")]
    Unknown {
        /// The name asked for.
        name: String,
    },
    /// The value fails the parameter's check.
    #[error("{name} {wanted}{detail}")]
    Invalid {
        /// The parameter.
        name: &'static str,
        /// What it accepts, as `must be ...`.
        wanted: String,
        /// More on the failure (with its leading space), or empty.
        detail: String,
    },
}

const SPLITS: &[&str] = &["train", "test"];
const OBS_MODES: &[&str] = &["dict", "flat"];
const ACTION_MODES: &[&str] = &["discrete", "continuous"];
const RENDER_MODES: &[&str] = &["human", "rgb_array"];
const PLANNERS: &[&str] = &["mcts", "exact"];
const VARIANTS: &[&str] = &["tuned", "paper"];
const REWARD_SHARING: &[&str] = &["team", "agent"];
const REPLANS: &[&str] = &["node", "step"];
const HEATCUBES: &[&str] = &["fresh", "env"];

/// The greedy policy's sensing threshold, a fraction of the gain map's maximum.
pub const GREEDY_SENSE_THRESHOLD: f64 = 0.5;
/// The greedy policy's smallest map maximum worth a measurement.
pub const GREEDY_MIN_GAIN: f64 = 1e-6;

fn text(s: impl ToString) -> Value {
    Value::Str(s.to_string())
}

fn action_mode_name(m: ActionMode) -> &'static str {
    match m {
        ActionMode::Discrete => "discrete",
        ActionMode::Continuous => "continuous",
    }
}

fn sharing_name(r: RewardSharing) -> &'static str {
    match r {
        RewardSharing::Team => "team",
        RewardSharing::PerAgent => "agent",
    }
}

/// A row of `scopes` from its name, check, default and doc.
fn rows_in(scopes: &'static [Scope]) -> impl Fn(&'static str, Check, Value, &'static str) -> Param {
    move |name, check, default, doc| Param {
        name,
        check,
        default,
        scopes,
        doc,
    }
}

/// The table: the rows of each scope, in this order.
fn table() -> Vec<Param> {
    [
        env_rows(),
        multi_rows(),
        planner_rows(),
        evaluation_rows(),
        dataset_rows(),
        policy_rows(),
    ]
    .concat()
}

/// The single env's settings (the vector and multi envs take them too).
fn env_rows() -> Vec<Param> {
    let env = EnvConfig::default();
    let row = rows_in(&[Scope::Env]);
    vec![
        row("scene", Check::Scene, text("atc"), "built-in scene, any case: atc, thor, sim3 .. sim7 (set by the env id)"),
        row(
            "include_empty",
            Check::Bool,
            Value::Bool(false),
            "keep the class () of paths crossing no ray (the paper's ablation)",
        ),
        row(
            "reward_mode",
            Check::Gain,
            text(env.reward_mode),
            "the realised gain the reward is: a gain of hig_env.GAINS (homotopic, metric, hybrid, gated, trajectory, the last three with optional weights)",
        ),
        row(
            "measurement_cost",
            Check::Float {
                min: 0.0,
                max: MAX_COST,
            },
            Value::Float(env.measurement_cost),
            "subtracted from the reward of every sensing action",
        ),
        row(
            "action_mode",
            Check::Choice(ACTION_MODES),
            text(action_mode_name(env.action_mode)),
            "discrete: 9 moves x sense or not; continuous: Box(-1, 1, (3,))",
        ),
        row(
            "data_dir",
            Check::Path,
            Value::None,
            "real data folder; None: $HIG_ENV_DATA, else synthetic data with a SyntheticDataWarning",
        ),
        row(
            "test_data_dir",
            Check::Path,
            Value::None,
            "real test trajectories from other files than data_dir (other hours or days); the training split and the model stay data_dir's",
        ),
        row(
            "split",
            Check::Choice(SPLITS),
            text("train"),
            "which split the episodes replay",
        ),
        Param {
            scopes: &[Scope::Env, Scope::Evaluation],
            ..row(
                "seed_dataset",
                Check::Seed,
                Value::Int(0),
                "seed of the dataset split (and of the synthetic generator and the model fit)",
            )
        },
        row(
            "t_len",
            Check::Int { min: 3, max: i64::MAX },
            Value::Int(DEFAULT_T_LEN as i64),
            "points per trajectory T (the episode has T - 1 steps)",
        ),
        row(
            "gain_map",
            Check::Bool,
            Value::Bool(env.gain_map),
            "include the next step's expected-gain map in the observation",
        ),
        row(
            "obs_mode",
            Check::Choice(OBS_MODES),
            text("dict"),
            "dict (a Dict of Boxes) or flat (one Box, the fields in sorted key order)",
        ),
        row(
            "n_components",
            Check::Components,
            text("auto"),
            "Gaussian components per class of the fitted model: auto (chosen per class by cross-validated held-out log-likelihood), paper (ATC 3, THÖR 4, sim 1) or a positive integer",
        ),
        row(
            "reg_covar",
            Check::RegCovar,
            text("auto"),
            "relative covariance ridge of the model: auto (chosen the same way) or a number >= 0 (the paper's is 1e-6)",
        ),
        row(
            "node_map",
            Check::Bool,
            Value::Bool(env.node_map),
            "include the node_value and node_wait observations (the planner's reachable nodes)",
        ),
        row(
            "class_view",
            Check::Choice(&ClassView::NAMES),
            text(env.class_view.name()),
            "index (one observation slot per class and component of the fitted model, in its order) or ranked (the 4 largest class probabilities and component weights, largest first: the same meaning on every dataset of a scene)",
        ),
        row(
            "render_mode",
            Check::OptionalChoice(RENDER_MODES),
            Value::None,
            "rgb_array or human",
        ),
        row(
            "render_gain_map",
            Check::Bool,
            Value::Bool(true),
            "draw the expected-gain map (the gain_map observation) under the frame; False leaves the scene bare",
        ),
        Param {
            scopes: &[Scope::Env, Scope::Evaluation, Scope::Dataset],
            ..row(
                "cache",
                Check::Cache,
                Value::Bool(true),
                "read and write built datasets and fitted models in the cache folder ($HIG_ENV_CACHE_DIR, else the user cache folder), in another folder, or nowhere (False)",
            )
        },
    ]
}

/// The multi-robot env's own settings.
fn multi_rows() -> Vec<Param> {
    let row = rows_in(&[Scope::Multi]);
    vec![
        row(
            "n_robots",
            Check::Int { min: 1, max: i64::MAX },
            Value::Int(DEFAULT_ROBOTS as i64),
            "robots of the team",
        ),
        row(
            "n_targets",
            Check::Int { min: 1, max: i64::MAX },
            Value::Int(DEFAULT_TARGETS as i64),
            "pedestrians tracked at once",
        ),
        row(
            "reward",
            Check::Choice(REWARD_SHARING),
            text(sharing_name(RewardSharing::default())),
            "team: every robot gets the team's reward; agent: its own",
        ),
        row(
            "floor",
            Check::Float { min: 0.0, max: 1.0 },
            Value::Float(LATER_ROBOT_FLOOR),
            "the team planner's allocation floor for later robots",
        ),
        row(
            "unseen",
            Check::Float {
                min: 1.0,
                max: f64::INFINITY,
            },
            Value::Float(UNSEEN_WEIGHT),
            "the keeping team planner's weight of a target not detected since t = 0",
        ),
        row(
            "keep_floor",
            Check::Float { min: 0.0, max: 1.0 },
            Value::Float(KEEP_FLOOR),
            "the keeping team planner's floor for later robots (0: each on its own reachable maximum)",
        ),
    ]
}

/// The planning calls' settings.
fn planner_rows() -> Vec<Param> {
    let row = rows_in(&[Scope::Planner]);
    vec![
        row(
            "gain",
            Check::Gain,
            text(GainKind::Homotopic),
            "the expected gain of the heatcube the planner plans on",
        ),
        row(
            "planner",
            Check::Choice(PLANNERS),
            text("mcts"),
            "MCTS or the exact longest path over the nodes",
        ),
        row(
            "variant",
            Check::Choice(VARIANTS),
            text("tuned"),
            "MCTS settings: tuned, or the paper's Algorithm 1",
        ),
        row(
            "iterations",
            Check::Int {
                min: 1,
                max: u32::MAX as i64,
            },
            Value::Int(DEFAULT_ITERATIONS as i64),
            "MCTS iterations per planning call",
        ),
        row(
            "threshold",
            Check::Float { min: 0.0, max: 1.0 },
            Value::Float(DEFAULT_THRESHOLD),
            "node threshold, a fraction of the heatcube's maximum",
        ),
    ]
}

/// The settings of the experiment's and the bench's evaluation.
fn evaluation_rows() -> Vec<Param> {
    let row = rows_in(&[Scope::Evaluation]);
    vec![
        row(
            "eval_reward_mode",
            Check::Gain,
            text(GainKind::Trajectory(crate::gain::TrajectoryGain::DEFAULT)),
            "the bench's reward, the return of every row: the planner's objective (the trajectory gain)",
        ),
        row(
            "eval_measurement_cost",
            Check::Float {
                min: 0.0,
                max: MAX_COST,
            },
            Value::Float(crate::gain::kind::TRAJECTORY_COST),
            "the bench's cost per measurement, the trajectory gain's cost c",
        ),
        row(
            "eval_split",
            Check::Choice(SPLITS),
            text("test"),
            "the split the experiment and the bench evaluate on",
        ),
    ]
}

/// The dataset calls' settings (`split`, `include_empty`, `t_len` and `cache` are the env's rows).
fn dataset_rows() -> Vec<Param> {
    let row = rows_in(&[Scope::Dataset]);
    vec![
        Param {
            scopes: &[Scope::Dataset, Scope::Planner, Scope::Policy],
            ..row(
                "seed",
                Check::Seed,
                Value::Int(0),
                "seed of the call's random draws: the dataset split and the synthetic generator, the planner's rollouts, the experiment's episodes (RandomPolicy also takes None: fresh OS entropy)",
            )
        },
        row(
            "n_walkers",
            Check::OptionalInt { min: 1 },
            Value::None,
            "walkers of the synthetic generator; None: the scene's own number",
        ),
        row(
            "min_class_count",
            Check::IntOrScene { min: 1 },
            text("scene"),
            "keep the classes with at least this many training tracks; scene: ATC 8, THÖR 5, simulated 48",
        ),
        row(
            "max_train_per_class",
            Check::Cap,
            text("scene"),
            "training tracks kept per class; scene: ATC and THÖR 100, simulated 48; None: no cap",
        ),
        row(
            "max_test_per_class",
            Check::Cap,
            text("scene"),
            "test tracks kept per class; scene: ATC and THÖR 20, simulated 12; None: no cap",
        ),
        row(
            "test_fraction",
            Check::Fraction,
            Value::Float(DEFAULT_TEST_FRACTION),
            "share of each class held out for testing (random split)",
        ),
        row(
            "resampling",
            Check::Choice(&Resampling::NAMES),
            text(Resampling::default().name()),
            "index: uniform in sample index (the paper); time: uniform in time",
        ),
        row(
            "strict",
            Check::Bool,
            Value::Bool(false),
            "a text file of the data folders that fits no format is an error, not a DataFileWarning",
        ),
        row(
            "warn",
            Check::Bool,
            Value::Bool(true),
            "warn (SyntheticDataWarning) when no real data is configured and the synthetic dataset is returned",
        ),
    ]
}

/// The baseline policies' settings.
fn policy_rows() -> Vec<Param> {
    let row = rows_in(&[Scope::Policy]);
    vec![
        row(
            "sense_threshold",
            Check::Float { min: 0.0, max: 1.0 },
            Value::Float(GREEDY_SENSE_THRESHOLD),
            "the greedy policy senses where the gain is at least this fraction of the map's maximum",
        ),
        row(
            "min_gain",
            Check::Float {
                min: 0.0,
                max: f64::INFINITY,
            },
            Value::Float(GREEDY_MIN_GAIN),
            "the greedy policy senses only when the map's maximum is above this",
        ),
        row(
            "replan",
            Check::Choice(REPLANS),
            text("node"),
            "the MCTS policy replans at each node it reaches, or at every step",
        ),
        row(
            "heatcube",
            Check::Choice(HEATCUBES),
            text("fresh"),
            "the MCTS policy plans on a fresh heatcube of its own gain, or on the env's",
        ),
    ]
}

static TABLE: LazyLock<Vec<Param>> = LazyLock::new(table);

/// Every parameter, in the table's order.
pub fn parameters() -> &'static [Param] {
    &TABLE
}

/// The row of `name`.
pub fn param(name: &str) -> Result<&'static Param, ParamError> {
    TABLE
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| ParamError::Unknown { name: name.into() })
}

/// Python's repr of a tuple (`('a', 'b')`) or list (`['a', 'b']`) of strings.
fn py_seq(items: &[&str], open: char, close: char) -> String {
    let mut s = String::from(open);
    for (i, it) in items.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        let _ = write!(s, "'{it}'");
    }
    if open == '(' && items.len() == 1 {
        s.push(',');
    }
    s.push(close);
    s
}

/// The largest cost per measurement, `1e12` (the largest gain weight): a cost near `f64::MAX`
/// made every return `-inf` and the intervals `nan`; with this bound the sums over any run stay
/// finite.
const MAX_COST: f64 = crate::gain::MetricWeight::MAX;

fn bound(v: f64) -> String {
    format!("{v}")
}

impl Check {
    /// What the check accepts, as the `must be ...` of an error message.
    pub fn wanted(&self) -> String {
        match self {
            Check::Bool => "must be a bool".into(),
            Check::Int { min, max } if *max == i64::MAX => format!("must be an integer >= {min}"),
            Check::Int { min, max } => format!("must be an integer in [{min}, {max}]"),
            Check::Float { min, max } if max.is_infinite() => {
                format!("must be a finite number >= {}", bound(*min))
            }
            Check::Float { min, max } => {
                format!("must be a finite number in [{}, {}]", bound(*min), bound(*max))
            }
            Check::Choice(options) => format!("must be one of {}", py_seq(options, '(', ')')),
            Check::OptionalChoice(options) => {
                format!("must be one of {} or None", py_seq(options, '[', ']'))
            }
            Check::Scene => format!("must be one of {}", py_seq(&BUILTIN_SCENES, '(', ')')),
            Check::Gain => format!(
                "must be one of {}, 'hybrid:<weight>', 'gated:<weight>' or \
                 'trajectory:<mu>[:<cost>]' with numbers in [0, 1e12] and no spaces",
                py_seq(&GainKind::NAMES, '(', ')')
            ),
            Check::Path => "must be a path".into(),
            Check::Components => "must be a positive integer, \"auto\" or \"paper\"".into(),
            Check::RegCovar => "must be a finite number >= 0 or \"auto\"".into(),
            Check::Seed => format!("must be an integer in [0, {}]", u64::MAX),
            Check::OptionalInt { min } => format!("must be an integer >= {min} or None"),
            Check::IntOrScene { min } => format!("must be an integer >= {min} or \"scene\""),
            Check::Cap => "must be an integer >= 1, None (no cap) or \"scene\"".into(),
            Check::Fraction => "must be a finite number in [0, 1)".into(),
            Check::Cache => "must be True, False or a folder path".into(),
        }
    }

    /// The accepted strings of a choice (the built-in scenes for [`Check::Scene`]).
    pub fn choices(&self) -> Option<&'static [&'static str]> {
        match self {
            Check::Choice(options) | Check::OptionalChoice(options) => Some(options),
            Check::Scene => Some(&BUILTIN_SCENES),
            _ => None,
        }
    }

    /// The Python type the check accepts, for the docs.
    pub fn type_name(&self) -> &'static str {
        match self {
            Check::Bool => "bool",
            Check::Int { .. } | Check::Seed => "int",
            Check::OptionalInt { .. } => "int | None",
            Check::IntOrScene { .. } => "int | str",
            Check::Cap => "int | str | None",
            Check::Fraction => "float",
            Check::Cache => "bool | str | os.PathLike",
            Check::Float { .. } => "float",
            Check::Choice(_) | Check::Scene | Check::Gain => "str",
            Check::OptionalChoice(_) => "str | None",
            Check::Path => "str | os.PathLike | None",
            Check::Components => "int | str",
            Check::RegCovar => "float | str",
        }
    }
}

fn float_of(input: &Input<'_>) -> Option<Option<f64>> {
    match *input {
        Input::Int(i) => Some(Some(i as f64)),
        Input::UInt(u) => Some(Some(u as f64)),
        Input::BigInt(f) => Some(f),
        Input::Float(f) => Some(Some(f)),
        _ => None,
    }
}

impl Param {
    /// A path argument: any string without a NUL character.
    fn path(&self, s: &str) -> Result<Value, ParamError> {
        if s.contains('\0') {
            Err(ParamError::Invalid {
                name: self.name,
                wanted: "must not contain a NUL character".into(),
                detail: String::new(),
            })
        } else {
            Ok(Value::Str(s.into()))
        }
    }

    /// The checked value of `input` for this parameter.
    pub fn check(&self, input: &Input<'_>) -> Result<Value, ParamError> {
        let fail = |detail: String| ParamError::Invalid {
            name: self.name,
            wanted: self.check.wanted(),
            detail,
        };
        let ok = |c: bool, v: Value| if c { Ok(v) } else { Err(fail(String::new())) };
        match (&self.check, input) {
            (Check::Bool, Input::Bool(b)) => Ok(Value::Bool(*b)),
            (Check::Int { min, max }, Input::Int(i)) => ok(i >= min && i <= max, Value::Int(*i)),
            (Check::Float { min, max }, _) => match float_of(input) {
                Some(Some(f)) => ok(f.is_finite() && f >= *min && f <= *max, Value::Float(f)),
                Some(None) => Err(fail(" (out of range)".into())),
                None => Err(fail(String::new())),
            },
            (Check::Choice(options), Input::Str(s)) => ok(options.contains(s), Value::Str((*s).into())),
            (Check::OptionalChoice(_), Input::None) => Ok(Value::None),
            (Check::OptionalChoice(options), Input::Str(s)) => ok(options.contains(s), Value::Str((*s).into())),
            (Check::Scene, Input::Str(s)) => {
                let lower = s.to_lowercase();
                ok(BUILTIN_SCENES.contains(&lower.as_str()), Value::Str(lower))
            }
            (Check::Gain, Input::Str(s)) => match s.parse::<GainKind>() {
                Ok(_) => Ok(Value::Str((*s).into())),
                Err(e) => Err(fail(format!(" ({e})"))),
            },
            (Check::Path, Input::None) => Ok(Value::None),
            (Check::Path | Check::Cache, Input::Str(s)) => self.path(s),
            (Check::Path, _) => Err(fail(" (a str or os.PathLike)".into())),
            (Check::Cache, Input::Bool(b)) => Ok(Value::Bool(*b)),
            (Check::Seed, Input::Int(i)) => ok(*i >= 0, Value::Int(*i)),
            (Check::Seed, Input::UInt(u)) => Ok(Value::UInt(*u)),
            (Check::OptionalInt { .. } | Check::Cap, Input::None) => Ok(Value::None),
            (Check::OptionalInt { min } | Check::IntOrScene { min }, Input::Int(i)) => ok(i >= min, Value::Int(*i)),
            (Check::Cap, Input::Int(i)) => ok(*i >= 1, Value::Int(*i)),
            (Check::IntOrScene { .. } | Check::Cap, Input::Str(s)) => ok(*s == "scene", Value::Str((*s).into())),
            (Check::Fraction, _) => match float_of(input) {
                Some(Some(f)) => ok(f.is_finite() && (0.0..1.0).contains(&f), Value::Float(f)),
                Some(None) => Err(fail(" (out of range)".into())),
                None => Err(fail(String::new())),
            },
            (Check::Components, Input::Int(i)) => ok(*i >= 1, Value::Int(*i)),
            (Check::Components, Input::Str(s)) => ok(*s == "auto" || *s == "paper", Value::Str((*s).into())),
            (Check::RegCovar, Input::Str(s)) => ok(*s == "auto", Value::Str((*s).into())),
            (Check::RegCovar, _) => match float_of(input) {
                Some(Some(f)) => ok(f.is_finite() && f >= 0.0, Value::Float(f)),
                Some(None) => Err(fail(" (out of range)".into())),
                None => Err(fail(String::new())),
            },
            _ => Err(fail(String::new())),
        }
    }
}

/// The checked value of the argument `input` of the parameter `name`.
pub fn check(name: &str, input: &Input<'_>) -> Result<Value, ParamError> {
    param(name)?.check(input)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_default_passes_its_own_check() {
        for p in parameters() {
            let input = match &p.default {
                Value::None => Input::None,
                Value::Bool(b) => Input::Bool(*b),
                Value::Int(i) => Input::Int(*i),
                Value::UInt(u) => Input::UInt(*u),
                Value::Float(f) => Input::Float(*f),
                Value::Str(s) => Input::Str(s),
            };
            assert_eq!(p.check(&input).as_ref(), Ok(&p.default), "{}", p.name);
        }
    }

    #[test]
    fn names_are_unique_and_documented() {
        let mut names: Vec<_> = parameters().iter().map(|p| p.name).collect();
        names.sort_unstable();
        let n = names.len();
        names.dedup();
        assert_eq!(names.len(), n);
        assert!(parameters().iter().all(|p| !p.doc.is_empty() && !p.scopes.is_empty()));
    }

    #[test]
    fn defaults_come_from_the_owning_configs() {
        let v = |n: &str| param(n).unwrap().default.clone();
        assert_eq!(v("iterations"), Value::Int(5000));
        assert_eq!(v("threshold"), Value::Float(0.8));
        assert_eq!(v("reward_mode"), Value::Str("homotopic".into()));
        assert_eq!(v("t_len"), Value::Int(100));
        assert_eq!(v("action_mode"), Value::Str("discrete".into()));
    }

    #[test]
    fn checks_name_the_parameter_and_refuse_garbage() {
        let msg = |n: &str, i: Input<'_>| check(n, &i).unwrap_err().to_string();
        assert_eq!(msg("t_len", Input::Int(2)), "t_len must be an integer >= 3");
        assert_eq!(msg("t_len", Input::Float(10.0)), "t_len must be an integer >= 3");
        assert_eq!(msg("gain_map", Input::Int(1)), "gain_map must be a bool");
        assert_eq!(
            msg("split", Input::Str("val")),
            "split must be one of ('train', 'test')"
        );
        assert!(msg("threshold", Input::Float(f64::NAN)).contains("in [0, 1]"));
        assert!(msg("measurement_cost", Input::BigInt(None)).ends_with("(out of range)"));
        assert!(check("reward_mode", &Input::Str("hybrid:1e308")).is_err());
        assert!(msg("data_dir", Input::Str("a\0b")).contains("NUL"));
        assert!(matches!(check("nope", &Input::None), Err(ParamError::Unknown { .. })));
        assert_eq!(check("scene", &Input::Str("ATC")), Ok(Value::Str("atc".into())));
        assert_eq!(check("n_components", &Input::Int(3)), Ok(Value::Int(3)));
        assert_eq!(check("reg_covar", &Input::Int(0)), Ok(Value::Float(0.0)));
        assert!(check("n_components", &Input::Bool(true)).is_err());
        assert!(check("iterations", &Input::Bool(true)).is_err());
    }

    #[test]
    fn the_dataset_and_policy_rows_check_their_own_forms() {
        assert_eq!(check("seed", &Input::UInt(u64::MAX)), Ok(Value::UInt(u64::MAX)));
        assert!(check("seed", &Input::Int(-1)).is_err());
        assert!(check("seed", &Input::BigInt(Some(1e30))).is_err());
        assert_eq!(check("max_test_per_class", &Input::None), Ok(Value::None));
        assert_eq!(
            check("max_test_per_class", &Input::Str("scene")),
            Ok(Value::Str("scene".into()))
        );
        assert!(check("max_test_per_class", &Input::Int(0)).is_err());
        assert!(check("min_class_count", &Input::None).is_err());
        assert_eq!(check("n_walkers", &Input::None), Ok(Value::None));
        assert!(check("test_fraction", &Input::Float(1.0)).is_err());
        assert_eq!(check("test_fraction", &Input::Int(0)), Ok(Value::Float(0.0)));
        assert_eq!(check("cache", &Input::Str("/tmp/c")), Ok(Value::Str("/tmp/c".into())));
        assert!(check("cache", &Input::Int(1)).is_err());
        assert_eq!(
            check("resampling", &Input::Str("cubic")).unwrap_err().to_string(),
            "resampling must be one of ('index', 'time')"
        );
        for r in [Resampling::SampleIndex, Resampling::Time] {
            assert_eq!(Resampling::from_name(r.name()), Some(r));
        }
    }
}
