//! Implicit-Crowds simulator files (Karamouzas et al., ACM TOG 2017; the fork behind the
//! paper's simulated datasets).
//!
//! Scenario file, whitespace separated:
//!
//! ```text
//! xmin xmax
//! ymin ymax
//! N
//! id sx sy gx gy v r      (N agent rows: start, goal, preferred speed, radius)
//! M                       (optional in old files)
//! id cx cy w h            (M axis-aligned boxes: centre and full widths)
//! ```
//!
//! Output file: one line per agent per run, `x0,y0,x1,y1,...,xK,yK,` (trailing comma), sample
//! k at time `k dt` with `dt = 0.2 s`; runs are appended, so the file holds `runs x N` lines in
//! blocks of N in scenario order.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{check_format, data_lines, number, read_text, split_row, Format, Line};
use crate::data::{DataError, Track};
use crate::scene::{geometry, linspace, SensingGrid};
use crate::{Point, Scene, SceneError};

/// Time step of the simulator's output, seconds (its `-dt` default).
pub const DT: f64 = 0.2;

/// One agent of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Agent {
    /// Agent id as written.
    pub id: String,
    /// Start position.
    pub start: Point,
    /// Goal position.
    pub goal: Point,
    /// Preferred speed, m/s.
    pub speed: f64,
    /// Radius, m.
    pub radius: f64,
}

/// One axis-aligned obstacle box of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObstacleBox {
    /// Box id as written.
    pub id: String,
    /// Centre.
    pub center: Point,
    /// Full widths in x and y.
    pub size: [f64; 2],
}

/// A parsed scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// `[xmin, xmax]`.
    pub x_bounds: [f64; 2],
    /// `[ymin, ymax]`.
    pub y_bounds: [f64; 2],
    /// Agents in file order.
    pub agents: Vec<Agent>,
    /// Obstacle boxes in file order.
    pub boxes: Vec<ObstacleBox>,
}

struct Cursor<'a> {
    file: &'a str,
    lines: Vec<Line<'a>>,
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn end_line(&self) -> usize {
        self.lines.last().map_or(1, |l| l.no)
    }

    fn next(&mut self, what: &str) -> Result<Line<'a>, DataError> {
        let l = self
            .lines
            .get(self.pos)
            .copied()
            .ok_or_else(|| DataError::MissingRows {
                file: self.file.to_string(),
                line: self.end_line(),
                what: what.to_string(),
            })?;
        self.pos += 1;
        Ok(l)
    }

    fn numbers(&mut self, what: &str, names: &[&'static str]) -> Result<(Line<'a>, Vec<f64>), DataError> {
        let l = self.next(what)?;
        let fields = split_row(
            self.file,
            &l,
            l.text.split_whitespace().collect(),
            names.len(),
            Format::ImplicitScenario,
        )?;
        let vals = fields
            .iter()
            .zip(names)
            .enumerate()
            .map(|(c, (f, n))| number(self.file, l.no, c + 1, n, f))
            .collect::<Result<Vec<f64>, DataError>>()?;
        Ok((l, vals))
    }

    fn count(&mut self, what: &str, field: &'static str) -> Result<usize, DataError> {
        let (l, v) = self.numbers(what, &[field])?;
        let n = v[0];
        if n < 0.0 || n.fract() != 0.0 || n > 1e7 {
            return Err(DataError::BadValue {
                file: self.file.to_string(),
                line: l.no,
                field,
                value: l.text.trim().to_string(),
                reason: "must be a non-negative whole number".into(),
            });
        }
        Ok(n as usize)
    }

    fn bounds(&mut self, what: &str, names: [&'static str; 2]) -> Result<[f64; 2], DataError> {
        let (l, v) = self.numbers(what, &names)?;
        if v[0] >= v[1] {
            return Err(DataError::BadValue {
                file: self.file.to_string(),
                line: l.no,
                field: names[1],
                value: l.text.trim().to_string(),
                reason: format!("the upper bound must exceed the lower bound {}", v[0]),
            });
        }
        Ok([v[0], v[1]])
    }
}

/// Parse the text of a scenario file (`file` names it in errors).
pub fn parse_scenario(file: &str, text: &str) -> Result<Scenario, DataError> {
    let lines = data_lines(text);
    let Some(first) = lines.first() else {
        return Err(DataError::EmptyFile { file: file.to_string() });
    };
    check_format(file, first, Format::ImplicitScenario)?;
    let mut c = Cursor { file, lines, pos: 0 };
    let x_bounds = c.bounds("the x bounds line", ["xmin", "xmax"])?;
    let y_bounds = c.bounds("the y bounds line", ["ymin", "ymax"])?;
    let n = c.count("the number of agents", "agent count")?;
    let mut agents = Vec::with_capacity(n);
    for i in 0..n {
        let what = format!("agent row {} of {n}", i + 1);
        let (l, v) = c.numbers(
            &what,
            &["id", "start x", "start y", "goal x", "goal y", "speed", "radius"],
        )?;
        agents.push(Agent {
            id: l.text.split_whitespace().next().unwrap_or_default().to_string(),
            start: [v[1], v[2]],
            goal: [v[3], v[4]],
            speed: v[5],
            radius: v[6],
        });
    }
    let mut boxes = Vec::new();
    if c.pos < c.lines.len() {
        let m = c.count("the number of obstacles", "obstacle count")?;
        for i in 0..m {
            let what = format!("obstacle row {} of {m}", i + 1);
            let (l, v) = c.numbers(&what, &["id", "centre x", "centre y", "width", "height"])?;
            if v[3] <= 0.0 || v[4] <= 0.0 {
                return Err(DataError::BadValue {
                    file: file.to_string(),
                    line: l.no,
                    field: "width",
                    value: l.text.trim().to_string(),
                    reason: "box widths must be positive".into(),
                });
            }
            boxes.push(ObstacleBox {
                id: l.text.split_whitespace().next().unwrap_or_default().to_string(),
                center: [v[1], v[2]],
                size: [v[3], v[4]],
            });
        }
    }
    if let Some(extra) = c.lines.get(c.pos) {
        return Err(DataError::BadValue {
            file: file.to_string(),
            line: extra.no,
            field: "row",
            value: extra.text.trim().to_string(),
            reason: "unexpected row after the last obstacle".into(),
        });
    }
    Ok(Scenario {
        x_bounds,
        y_bounds,
        agents,
        boxes,
    })
}

/// Load a scenario file.
pub fn load_scenario(path: &Path) -> Result<Scenario, DataError> {
    parse_scenario(&path.display().to_string(), &read_text(path)?)
}

/// Parse the text of an output file: one track per line, id = 0-based line index among the data
/// lines, times `k dt`.
pub fn parse_output(file: &str, text: &str, dt: f64) -> Result<Vec<Track>, DataError> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(DataError::config("dt", dt, "must be positive"));
    }
    let lines = data_lines(text);
    let Some(first) = lines.first() else {
        return Err(DataError::EmptyFile { file: file.to_string() });
    };
    check_format(file, first, Format::ImplicitOutput)?;
    let mut out = Vec::with_capacity(lines.len());
    for (i, l) in lines.iter().enumerate() {
        let t = l.text.trim();
        let trailing = t.ends_with(',');
        let body = t.strip_suffix(',').unwrap_or(t);
        let fields: Vec<&str> = body.split(',').collect();
        if l.unterminated && (!trailing || fields.len() % 2 == 1) {
            return Err(DataError::TruncatedLine {
                file: file.to_string(),
                line: l.no,
                detail: format!("{} values, the line stops without its closing comma", fields.len()),
            });
        }
        if fields.len() % 2 == 1 {
            return Err(DataError::BadValue {
                file: file.to_string(),
                line: l.no,
                field: "coordinates",
                value: format!("{} values", fields.len()),
                reason: "an output line holds x,y pairs (an even number of values)".into(),
            });
        }
        let mut points = Vec::with_capacity(fields.len() / 2);
        for (k, xy) in fields.chunks(2).enumerate() {
            let x = number(file, l.no, 2 * k + 1, "x", xy[0])?;
            let y = number(file, l.no, 2 * k + 2, "y", xy[1])?;
            points.push([x, y]);
        }
        out.push(Track {
            id: i.to_string(),
            times: (0..points.len()).map(|k| k as f64 * dt).collect(),
            points,
            read: Default::default(),
        });
    }
    Ok(out)
}

/// Load an output file.
pub fn load_output(path: &Path, dt: f64) -> Result<Vec<Track>, DataError> {
    parse_output(&path.display().to_string(), &read_text(path)?, dt)
}

/// Load a matched (scenario, output) pair. The output must hold whole runs (its line count a
/// multiple of the scenario's agent count); track ids become `run<r>/agent<id>`.
pub fn load_pair(scenario: &Path, output: &Path) -> Result<(Scenario, Vec<Track>), DataError> {
    let sc = load_scenario(scenario)?;
    let mut tracks = load_output(output, DT)?;
    let n = sc.agents.len();
    if n == 0 || tracks.len() % n != 0 {
        return Err(DataError::BadValue {
            file: output.display().to_string(),
            line: tracks.len(),
            field: "line count",
            value: tracks.len().to_string(),
            reason: format!("not a whole number of runs of the {n} agents of {}", scenario.display()),
        });
    }
    for (i, t) in tracks.iter_mut().enumerate() {
        t.id = format!("run{}/agent{}", i / n, sc.agents[i % n].id);
    }
    Ok((sc, tracks))
}

impl Scenario {
    /// The scene of this scenario: the rectangular domain of its bounds and one obstacle per
    /// distinct box, with a 10 x 10 sensing grid 1 m inside the bounds.
    ///
    /// The representative point of a box is its centre, except where several boxes share a
    /// centre x (stacked boxes, as in grid layouts): their rays would coincide, so the
    /// representative x of the j-th of m such boxes (by centre y) is moved to
    /// `cx + 0.4 w (2 (j + 1) / (m + 1) - 1)`, still inside the box. Identical boxes are kept once.
    pub fn to_scene(&self, name: &str) -> Result<Scene, SceneError> {
        let [x0, x1] = self.x_bounds;
        let [y0, y1] = self.y_bounds;
        let boundary = geometry::axis_box([(x0 + x1) / 2.0, (y0 + y1) / 2.0], x1 - x0, y1 - y0);
        let mut boxes: Vec<&ObstacleBox> = Vec::new();
        for b in &self.boxes {
            if !boxes.iter().any(|o| o.center == b.center && o.size == b.size) {
                boxes.push(b);
            }
        }
        let obstacles = boxes
            .iter()
            .map(|b| {
                let mut same: Vec<&&ObstacleBox> = boxes.iter().filter(|o| o.center[0] == b.center[0]).collect();
                same.sort_by(|a, c| a.center[1].total_cmp(&c.center[1]));
                let m = same.len();
                let rep_x = if m > 1 {
                    let j = same.iter().position(|o| std::ptr::eq(**o, *b)).unwrap_or(0);
                    b.center[0] + 0.4 * b.size[0] * (2.0 * (j + 1) as f64 / (m + 1) as f64 - 1.0)
                } else {
                    b.center[0]
                };
                (geometry::axis_box(b.center, b.size[0], b.size[1]), [rep_x, b.center[1]])
            })
            .collect();
        let grid = SensingGrid {
            xs: linspace(x0 + 1.0, x1 - 1.0, 10),
            ys: linspace(y0 + 1.0, y1 - 1.0, 10),
            mask: vec![],
        };
        Scene::new(name, boundary, obstacles, grid)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::Fixture;
    use super::*;

    const SCEN: &str = "-10 10\n-10 10\n2\n0 -10.0 0.5 10.0 -4.5 1.0 0.25\n\
                        1 -10.0 -0.5 10.0 4.9 1.0 0.25\n2\n0 -3 0 2 2\n1 3 0 2 2\n";
    const OUT: &str = "-10,0.5,-9.8,0.4,\n-10,-0.5,-9.8,-0.4,-9.6,-0.3,\n";

    #[test]
    fn scenario_and_scene() {
        let s = parse_scenario("s.csv", SCEN).unwrap();
        assert_eq!(s.x_bounds, [-10.0, 10.0]);
        assert_eq!(s.agents.len(), 2);
        assert_eq!(s.agents[1].goal, [10.0, 4.9]);
        assert_eq!(s.boxes[1].center, [3.0, 0.0]);
        let scene = s.to_scene("twoObs").unwrap();
        assert_eq!(scene.n_obstacles(), 2);
        assert_eq!(scene.obstacles[0].rep, [-3.0, 0.0]);
        // Old files without an obstacle block, with CRLF line ends.
        let s = parse_scenario("s.csv", "-15 15\r\n-15 15\r\n1\r\n0 8 0 -7.9 0.0 1.3 0.5\r\n").unwrap();
        assert!(s.boxes.is_empty());
    }

    #[test]
    fn stacked_boxes_get_distinct_rays() {
        let text = "-10 10\n-10 10\n0\n4\n0 -5 -5 1 1\n1 -5 5 1 1\n2 5 5 1 1\n3 5 5 1 1\n";
        let s = parse_scenario("g.csv", text).unwrap();
        let scene = s.to_scene("grid").unwrap();
        assert_eq!(scene.n_obstacles(), 3);
        let xs: Vec<f64> = scene.rays.iter().map(|r| r.origin[0]).collect();
        assert!(xs[0] < -5.0 && xs[1] > -5.0 && xs[2] == 5.0, "{xs:?}");
        for o in &scene.obstacles {
            assert!(geometry::contains(&o.polygon, o.rep));
        }
    }

    #[test]
    fn output_tracks() {
        let t = parse_output("o.csv", OUT, DT).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[1].points, vec![[-10.0, -0.5], [-9.8, -0.4], [-9.6, -0.3]]);
        assert_eq!(t[1].times[2], 0.4);
        let fx = Fixture::new();
        let (s, t) = load_pair(&fx.file("s.csv", SCEN), &fx.file("o.csv", &format!("{OUT}{OUT}"))).unwrap();
        assert_eq!(s.agents.len(), 2);
        assert_eq!(t[3].id, "run1/agent1");
        let e = load_pair(
            &fx.file("s.csv", SCEN),
            &fx.file("o3.csv", "-10,0.5,\n-10,0.5,\n-10,0.5,\n"),
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                DataError::BadValue {
                    field: "line count",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn malformed() {
        let e = parse_output("o.csv", "-10,0.5,-9.8,0.4,\n-10,-0.5,-9.8", DT).unwrap_err();
        assert!(matches!(e, DataError::TruncatedLine { line: 2, .. }), "{e}");
        let e = parse_output("o.csv", "-10,0.5,-9.8,\n-10,-0.5,\n", DT).unwrap_err();
        assert!(matches!(e, DataError::BadValue { line: 1, .. }), "{e}");
        let e = parse_output("o.csv", "-10,0.5,-9.8,0.4,\n-10,oops,\n", DT).unwrap_err();
        assert!(
            matches!(
                e,
                DataError::BadNumber {
                    line: 2,
                    column: 2,
                    field: "y",
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            parse_output("o.csv", "", DT),
            Err(DataError::EmptyFile { .. })
        ));
        let e = parse_output("o.csv", SCEN, DT).unwrap_err();
        assert!(
            matches!(e, DataError::OtherFormat { line: 1, .. }) && e.to_string().contains("scenario"),
            "{e}"
        );

        let e = parse_scenario("s.csv", OUT).unwrap_err();
        assert!(matches!(e, DataError::OtherFormat { line: 1, .. }), "{e}");
        let e = parse_scenario("s.csv", "-10 10\n-10 10\n3\n0 -10.0 0.5 10.0 -4.5 1.0 0.25\n").unwrap_err();
        assert!(
            matches!(e, DataError::MissingRows { line: 4, .. }) && e.to_string().contains("agent row 2 of 3"),
            "{e}"
        );
        let e = parse_scenario("s.csv", "-10 10\n-10 10\n1\n0 -10.0 0.5 10.0 -4.5 1.0\n").unwrap_err();
        assert!(
            matches!(
                e,
                DataError::WrongColumnCount {
                    line: 4,
                    expected: 7,
                    found: 6,
                    ..
                }
            ),
            "{e}"
        );
        let e = parse_scenario("s.csv", "-10 10\n-10 10\n1\n0 -10.0 0.5 10.0 -4.5 1.0 0.2").unwrap();
        assert_eq!(e.agents.len(), 1);
        let e = parse_scenario("s.csv", "-10 10\n-10 10\n1\n0 -10.0 0.5 10.0 -4.5 1.0").unwrap_err();
        assert!(matches!(e, DataError::TruncatedLine { line: 4, .. }), "{e}");
        let e = parse_scenario("s.csv", "-10 10\n-10 10\ntwo\n").unwrap_err();
        assert!(
            matches!(
                e,
                DataError::BadNumber {
                    line: 3,
                    field: "agent count",
                    ..
                }
            ),
            "{e}"
        );
        let e = parse_scenario("s.csv", "-10 10\n-10 10\n1.5\n").unwrap_err();
        assert!(matches!(e, DataError::BadValue { line: 3, .. }), "{e}");
        let e = parse_scenario("s.csv", "10 -10\n-10 10\n0\n").unwrap_err();
        assert!(matches!(e, DataError::BadValue { line: 1, .. }), "{e}");
    }
}
