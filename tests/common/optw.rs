//! Random OPTW instances shared by the planner tests and benches.
#![allow(dead_code)]

use hig_env::planner::{Heatcube, Motion, Node, RobotState};
use hig_env::{Point, Scene};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// `n` random nodes in a `side` x `side` box at times `1 ..= t_max`, sorted by time, values in
/// (0, 1], and a robot at a random point at t = 0.
pub fn random_instance(rng: &mut ChaCha8Rng, n: usize, side: f64, t_max: usize) -> (RobotState, Vec<Node>) {
    let mut nodes: Vec<Node> = (0..n)
        .map(|cell| Node {
            cell,
            pos: [rng.random_range(0.0..side), rng.random_range(0.0..side)],
            t: rng.random_range(1..=t_max),
            value: rng.random_range(0.05..=1.0),
        })
        .collect();
    nodes.sort_by_key(|n| n.t);
    let root = RobotState {
        pos: [rng.random_range(0.0..side), rng.random_range(0.0..side)],
        t: 0,
    };
    (root, nodes)
}

/// Best return by enumerating every time-ordered subsequence of the nodes (feasible iff each
/// node is reachable from the previous one, the first from the robot). `nodes` sorted by time.
pub fn brute_force(root: RobotState, nodes: &[Node], motion: &Motion) -> f64 {
    assert!(nodes.len() <= 20);
    let mut best = 0.0f64;
    for mask in 1u32..(1 << nodes.len()) {
        let mut at = (root.pos, root.t);
        let mut sum = 0.0;
        let mut ok = true;
        for (i, n) in nodes.iter().enumerate() {
            if mask >> i & 1 == 1 {
                if !motion.can_reach(at.0, at.1, n.pos, n.t) {
                    ok = false;
                    break;
                }
                sum += n.value;
                at = (n.pos, n.t);
            }
        }
        if ok {
            best = best.max(sum);
        }
    }
    best
}

/// Whether `path` is feasible from `root` and sums to `value`.
pub fn check_path(root: RobotState, path: &[Node], value: f64, motion: &Motion) {
    let mut at = (root.pos, root.t);
    let mut sum = 0.0;
    for n in path {
        assert!(
            motion.can_reach(at.0, at.1, n.pos, n.t),
            "infeasible step to {n:?} from {at:?}"
        );
        sum += n.value;
        at = (n.pos, n.t);
    }
    assert!(
        (sum - value).abs() <= 1e-9 * (1.0 + value.abs()),
        "path sums to {sum}, plan says {value}"
    );
}

/// The 96 active cells of the ATC sensing grid.
pub fn atc_cells() -> Vec<Point> {
    let scene = Scene::builtin("atc").expect("atc scene");
    scene.grid.active().into_iter().map(|i| scene.grid.point(i)).collect()
}

/// An ATC-like heatcube for the times `t_first ..= 98`: 1-4 smooth Gaussian blobs, each centred
/// near a cell, drifting at up to 0.8 m per step, with a Gaussian time envelope.
pub fn atc_like_cube(rng: &mut ChaCha8Rng, cells: &[Point], t_first: usize) -> Heatcube {
    let n_times = 99 - t_first;
    let n_blobs = rng.random_range(1..=4);
    struct Blob {
        c0: Point,
        vel: Point,
        tc: f64,
        width: f64,
        sigma: f64,
        amp: f64,
    }
    let blobs: Vec<Blob> = (0..n_blobs)
        .map(|_| {
            let c = cells[rng.random_range(0..cells.len())];
            let speed = if rng.random_bool(0.5) {
                0.0
            } else {
                rng.random_range(0.0..0.8)
            };
            let dir: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            Blob {
                c0: [c[0] + rng.random_range(-2.0..2.0), c[1] + rng.random_range(-2.0..2.0)],
                vel: [speed * dir.cos(), speed * dir.sin()],
                tc: rng.random_range(t_first as f64..98.0),
                width: rng.random_range(4.0..25.0),
                sigma: rng.random_range(3.0..8.0),
                amp: rng.random_range(0.3..1.0),
            }
        })
        .collect();
    let mut values = Vec::with_capacity(n_times * cells.len());
    for j in 0..n_times {
        let t = (t_first + j) as f64;
        for p in cells {
            let mut v = 0.0;
            for b in &blobs {
                let dt = t - b.tc;
                let c = [b.c0[0] + b.vel[0] * dt, b.c0[1] + b.vel[1] * dt];
                let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2);
                v += b.amp * (-d2 / (2.0 * b.sigma * b.sigma)).exp() * (-dt * dt / (2.0 * b.width * b.width)).exp();
            }
            values.push(v);
        }
    }
    Heatcube::new(t_first, n_times, cells.to_vec(), values).expect("valid cube")
}

/// A random ATC-like planning state: a cube from a random `t_first` in 1..=60 and the robot at a
/// random cell at `t_first - 1`.
pub fn atc_like_state(rng: &mut ChaCha8Rng, cells: &[Point]) -> (RobotState, Heatcube) {
    let t_first = rng.random_range(1..=60);
    let cube = atc_like_cube(rng, cells, t_first);
    let pos = cells[rng.random_range(0..cells.len())];
    (RobotState { pos, t: t_first - 1 }, cube)
}

/// The rows of `cube` from time `t0` on (`t0` inside the cube).
pub fn slice_from(cube: &Heatcube, t0: usize) -> Heatcube {
    let row = t0 - cube.t_first;
    let n = cube.cells.len();
    Heatcube::new(
        t0,
        cube.n_times - row,
        cube.cells.clone(),
        cube.values[row * n..].to_vec(),
    )
    .expect("valid slice")
}

/// The first cube (robot at a random cell, t = 0, cube from t = 1) from `seed` on whose node
/// count after thresholding lies in `sizes`, with its nodes and the seed used.
pub fn atc_like_with_nodes(
    seed: u64,
    sizes: std::ops::RangeInclusive<usize>,
) -> (RobotState, Heatcube, Vec<Node>, u64) {
    let cells = atc_cells();
    for s in seed.. {
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(s);
        let cube = atc_like_cube(&mut rng, &cells, 1);
        let nodes = cube.nodes(0.8).expect("valid cube");
        let root = RobotState {
            pos: cells[rng.random_range(0..cells.len())],
            t: 0,
        };
        let reachable = nodes
            .iter()
            .filter(|n| Motion::default().can_reach(root.pos, 0, n.pos, n.t))
            .count();
        if sizes.contains(&reachable) {
            return (root, cube, nodes, s);
        }
    }
    unreachable!("the seed space is unbounded")
}
