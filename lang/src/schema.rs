//! The keys a task file may contain: one table that drives unknown-key errors with
//! suggestions, value-shape checks, the canonical order the formatter writes, and the JSON
//! Schema of the TOML form.
//!
//! Meaning (units, ranges, references) is checked later, by `taskc-compiler`.

/// What a key's value must look like.
#[derive(Debug)]
pub enum Shape {
    /// A number or a list of numbers with an optional unit after it (`0.1 s`,
    /// `[0, 0, 90] deg`), or the name of a constant (`baxter.joint_min`). In TOML a value
    /// with a unit is a string: `"0.1 s"`.
    Quantity,
    /// A whole number, or the name of a constant.
    Integer,
    /// A list of whole numbers: demonstration indices.
    Integers,
    /// An identifier.
    Name,
    /// One of a fixed set of names.
    Choice(&'static [&'static str]),
    /// A state block's space: `R1` .. `R9`, `R12`, ... or `quat`.
    Space,
    /// A string literal: a path or a column prefix.
    Str,
    Bool,
    /// A list of column names (bare names or strings).
    Names,
    /// A table with fixed keys.
    Section(&'static [Field]),
    /// A table whose keys the user chooses (frame names, block names). `named` items are
    /// written `KEY NAME ...` in the DSL, one statement each.
    Map {
        item: &'static Shape,
        what: &'static str,
        named: bool,
    },
    /// Either a single value or a table of values by block name (`r = 9` or
    /// `r { position = 9 }`).
    ValueOrMap {
        value: &'static Shape,
        item: &'static Shape,
        what: &'static str,
    },
}

#[derive(Debug)]
pub struct Field {
    pub key: &'static str,
    pub shape: Shape,
    pub doc: &'static str,
}

const fn field(key: &'static str, shape: Shape, doc: &'static str) -> Field {
    Field { key, shape, doc }
}

pub const INIT_OPTIONS: &[&str] = &["kmeans", "kbins"];
pub const TOPOLOGY_OPTIONS: &[&str] = &["left_right", "ergodic"];
pub const TEMPORAL_OPTIONS: &[&str] = &["hsmm", "hmm", "none"];
pub const UPDATE_OPTIONS: &[&str] = &["rows", "newton"];
pub const ACCELERATION_OPTIONS: &[&str] = &["none", "squarem"];
pub const REPRODUCE_OPTIONS: &[&str] = &["lqt", "gmr", "gmr_lqt"];
pub const SOLVER_OPTIONS: &[&str] = &["riccati", "batch", "qp"];
pub const FRAME_SOURCES: &[&str] = &["columns", "constant", "pose", "identity"];
pub const FRAME_KINDS: &[&str] = &["pose", "pose2", "affine"];

/// The root of a task file, in the order the formatter writes it.
pub const ROOT: &[Field] = &[
    field(
        "task",
        Shape::Name,
        "The task's name. A file without it is a library of constants for `use`.",
    ),
    field(
        "use",
        Shape::Map {
            item: &Shape::Str,
            what: "namespace",
            named: true,
        },
        "Other task files whose constants are available as `NAMESPACE.NAME`: `use \"robots/baxter.task\" as baxter`. Paths are relative to this file.",
    ),
    field(
        "let",
        Shape::Map {
            item: &Shape::Quantity,
            what: "constant",
            named: true,
        },
        "Named constants, usable wherever a quantity is expected: `let joint_min = [...] rad`.",
    ),
    field(
        "dt",
        Shape::Quantity,
        "Time step of the demonstrations and of the reproduction, e.g. `0.1 s`; from 1 us to 1 h.",
    ),
    field(
        "derivatives",
        Shape::Integer,
        "Derivative order of the state: 0 (positions only) or 1 (positions and their first derivatives). Default 1.",
    ),
    field(
        "state",
        Shape::Map {
            item: &Shape::Space,
            what: "state block",
            named: false,
        },
        "The state layout, in order: each block is `R1`..`Rn` (Euclidean) or `quat` (unit quaternion w, x, y, z).",
    ),
    field(
        "input",
        Shape::Names,
        "State blocks that are inputs: time-like `R1` blocks the regression conditions on (`input = [time]`), never acted on by a frame nor controlled; a reproduction advances them by `dt` a step. Needs `derivatives = 0`.",
    ),
    field(
        "frame",
        Shape::Map {
            item: &Shape::Section(FRAME),
            what: "frame",
            named: true,
        },
        "Task frames (Sec. III): each is a pose, a planar pose or an affine map, read from demonstration columns or written as a constant, or the identity; at most 64.",
    ),
    field(
        "demos",
        Shape::Section(DEMOS),
        "Where the demonstrations are and how they are split.",
    ),
    field(
        "model",
        Shape::Section(MODEL),
        "The task-parameterized semi-tied HSMM to learn.",
    ),
    field(
        "controller",
        Shape::Section(CONTROLLER),
        "The linear quadratic tracking controller that reproduces the skill.",
    ),
    field(
        "scene",
        Shape::Section(SCENE),
        "An optional scene of the bundled simulator.",
    ),
];

const FRAME: &[Field] = &[
    field(
        "kind",
        Shape::Choice(FRAME_KINDS),
        "What the frame is: `pose` (position and unit quaternion; acts on R3 and quat blocks), `pose2` (planar position and angle; acts on R2 blocks) or `affine` (any invertible A and b over the Rn blocks it acts on). Default `pose`.",
    ),
    field(
        "from",
        Shape::Choice(FRAME_SOURCES),
        "Where the value comes from: `columns` of every demonstration, a `constant` written here (`pose` is the same), or `identity`.",
    ),
    field(
        "acts_on",
        Shape::Names,
        "The state blocks the frame acts on; the others pass through it unchanged. Default: every block its kind can act on.",
    ),
    field(
        "prefix",
        Shape::Str,
        "Column prefix for `from = columns`; default the frame's name. A pose has columns `NAME.p.x`, `NAME.p.y`, `NAME.p.z`, `NAME.q.w` .. `NAME.q.z`; a pose2 `NAME.p.x`, `NAME.p.y`, `NAME.theta` (rad); an affine frame over d values `NAME.b.1` .. `NAME.b.d` and `NAME.A.1.1` .. `NAME.A.d.d` (row by row).",
    ),
    field(
        "varying",
        Shape::Bool,
        "For `from = columns`: whether the pose may change from row to row (footnote 2). Default false: one pose per demonstration.",
    ),
    field(
        "position",
        Shape::Quantity,
        "For a constant pose: the origin, e.g. `[0.6, -0.2, 0] m` (a pose2: `[0.6, -0.2] m`).",
    ),
    field(
        "theta",
        Shape::Quantity,
        "For a constant pose2: the angle, counter-clockwise, e.g. `90 deg`. Default 0.",
    ),
    field(
        "b",
        Shape::Quantity,
        "For a constant affine frame: the offset, d plain numbers in the blocks' SI units.",
    ),
    field(
        "A",
        Shape::Quantity,
        "For a constant affine frame: the d x d matrix row by row, d^2 plain numbers; invertible.",
    ),
    field(
        "quat",
        Shape::Quantity,
        "For a constant pose: the orientation as a unit quaternion `[w, x, y, z]`.",
    ),
    field(
        "rpy",
        Shape::Quantity,
        "For a constant pose: the orientation as roll, pitch, yaw about fixed x, y, z axes, e.g. `[0, 0, 90] deg`.",
    ),
];

const DEMOS: &[Field] = &[
    field(
        "files",
        Shape::Str,
        "Glob pattern of the demonstration CSV files, relative to the task file. Every match must be a regular file. Demonstrations are numbered by the last run of digits in the file name without its extension (`demo_3.csv` and `demo_03.csv` are demonstration 3); N files must be numbered 1 to N, without a gap or a number used twice. A pattern without wildcards names one file, demonstration 1.",
    ),
    field(
        "train",
        Shape::Integers,
        "Demonstrations to train on, by number. Default: all that are not in `test`.",
    ),
    field(
        "test",
        Shape::Integers,
        "Demonstrations held out for evaluation.",
    ),
    field(
        "columns",
        Shape::Map {
            item: &Shape::Names,
            what: "state block",
            named: false,
        },
        "Column names of each block, overriding the defaults (`position.x`, `orientation.w`, ...).",
    ),
    field(
        "rate_columns",
        Shape::Map {
            item: &Shape::Names,
            what: "state block",
            named: false,
        },
        "Column names of each block's first derivative; without them the rates are computed by central differences.",
    ),
    field(
        "clock",
        Shape::Names,
        "Input blocks read from no column: the value of row k is `k dt`, from 0.",
    ),
];

const MODEL: &[Field] = &[
    field("k", Shape::Integer, "Number of Gaussians (HSMM states) K."),
    field(
        "alpha",
        Shape::Quantity,
        "Covariance tying factor of Eq. 10, from 0 (full covariances) to 1 (semi-tied).",
    ),
    field(
        "init",
        Shape::Choice(INIT_OPTIONS),
        "Initialisation: `kmeans` (seeded k-means++) or `kbins` (equal time bins).",
    ),
    field(
        "seed",
        Shape::Integer,
        "Seed of every random choice in training.",
    ),
    field(
        "cov_reg",
        Shape::Quantity,
        "Covariance regulariser: added to the diagonal of every component's sample covariance, with the matching penalty in the E-step so that EM stays monotone. Default 1e-5, at most 1e6.",
    ),
    field(
        "spread",
        Shape::Quantity,
        "How far reproductions may go beyond the demonstrated situations: each frame's Gaussian of each state is widened, at reproduction only, by this many times the scatter of the state's per-demonstration means in that frame, so that a frame the demonstrations did not agree in stops pulling; a frame that another frame predicts the state's positions better than in every direction is scaled down by how much worse it predicts, and the frame that alone holds a state is not widened by its own scatter. Default 0 (as trained), at most 1e6.",
    ),
    field(
        "em",
        Shape::Section(EM),
        "Limits of expectation-maximisation.",
    ),
    field(
        "semi_tied",
        Shape::Section(SEMI_TIED),
        "The semi-tied update of B = H^-1 (Eqs. 5-9).",
    ),
    field(
        "topology",
        Shape::Choice(TOPOLOGY_OPTIONS),
        "HMM transition structure: `left_right` or `ergodic`.",
    ),
    field(
        "temporal",
        Shape::Choice(TEMPORAL_OPTIONS),
        "The temporal model over the components: `hsmm` (explicit durations, the paper's), `hmm` (Baum-Welch, no durations) or `none` (the TP semi-tied GMM alone, reproduced by regression). Default `hsmm`.",
    ),
    field("hsmm", Shape::Section(HSMM), "Explicit state durations."),
];

const EM: &[Field] = &[
    field(
        "min_iter",
        Shape::Integer,
        "Iterations always run before convergence is tested.",
    ),
    field("max_iter", Shape::Integer, "Iterations at most."),
    field(
        "tol",
        Shape::Quantity,
        "EM and Baum-Welch stop when the objective (log-likelihood plus the regulariser's log-prior) per datapoint rises by less than this. Default 1e-4.",
    ),
    field(
        "acceleration",
        Shape::Choice(ACCELERATION_OPTIONS),
        "How EM and Baum-Welch move between models: `none` (one M-step per E-step, the paper's; default) or `squarem` (near the optimum, an extrapolation along every two M-steps, kept only when it raises the objective: the same optimum in fewer iterations). Semi-tied blends (0 < alpha < 1) always take plain steps.",
    ),
];

const SEMI_TIED: &[Field] = &[
    field(
        "b0",
        Shape::Quantity,
        "Initial scale of B = b0 I (the paper uses 0.1).",
    ),
    field(
        "update",
        Shape::Choice(UPDATE_OPTIONS),
        "How each EM iteration moves B: `rows` (row by row in closed form, Eq. 5, the paper's; default) or `newton` (quasi-Newton steps on all of B, far fewer EM iterations in many dimensions).",
    ),
    field(
        "sweeps",
        Shape::Integer,
        "Row-by-row sweeps over B (or quasi-Newton steps) per EM iteration. Default 1 for `rows`, 5 for `newton`.",
    ),
];

const HSMM: &[Field] = &[
    field(
        "d_max",
        Shape::Quantity,
        "Longest duration the forward variable considers, in `steps` or a time unit; at most the longest training demonstration. Default: from the fitted durations.",
    ),
    field(
        "duration_floor",
        Shape::Quantity,
        "Floor added to every duration's standard deviation, in `steps` or a time unit; at most the longest training demonstration.",
    ),
];

const CONTROLLER: &[Field] = &[
    field(
        "horizon",
        Shape::Quantity,
        "Length of the reproduction, in `steps` or a time unit. Default: the mean length of the training demonstrations.",
    ),
    field(
        "r",
        Shape::ValueOrMap {
            value: &Shape::Quantity,
            item: &Shape::Quantity,
            what: "state block",
        },
        "Control weight R of Eq. 17: one number for all coordinates, or one per block.",
    ),
    field(
        "q_reg",
        Shape::Quantity,
        "Regulariser lambda in Q_t = (Sigma_t + lambda I)^-1.",
    ),
    field(
        "solver",
        Shape::Choice(SOLVER_OPTIONS),
        "`riccati` (recursive), `batch` (lifted) or `qp` (osqp, with limits).",
    ),
    field(
        "reproduce",
        Shape::Choice(REPRODUCE_OPTIONS),
        "How a reproduction is made: `lqt` (LQT on the temporal model's plan, the default), `gmr` (regression of the outputs on the inputs, no controller) or `gmr_lqt` (LQT tracking the regression).",
    ),
    field(
        "limits",
        Shape::Map {
            item: &Shape::Section(LIMIT),
            what: "state block",
            named: false,
        },
        "Box limits on blocks' values, e.g. `position = { min = [0.3, -1.2, 0] m, max = [0.9, -0.6, 0.5] m }`.",
    ),
    field(
        "rate_limits",
        Shape::Map {
            item: &Shape::Section(LIMIT),
            what: "state block",
            named: false,
        },
        "Box limits on blocks' first derivatives, e.g. `position = { abs = 0.5 m/s }`.",
    ),
    field(
        "control_limits",
        Shape::Map {
            item: &Shape::Section(LIMIT),
            what: "state block",
            named: false,
        },
        "Box limits on the control (the acceleration of each block).",
    ),
];

const LIMIT: &[Field] = &[
    field(
        "min",
        Shape::Quantity,
        "Lower bound: one value or one per coordinate.",
    ),
    field(
        "max",
        Shape::Quantity,
        "Upper bound: one value or one per coordinate.",
    ),
    field(
        "abs",
        Shape::Quantity,
        "Symmetric bound: min = -abs, max = abs.",
    ),
];

const SCENE: &[Field] = &[
    field(
        "seed",
        Shape::Integer,
        "Seed of the scene's random configurations.",
    ),
    field(
        "valve",
        Shape::Section(VALVE_SCENE),
        "A valve wheel to turn (Sec. IV-B).",
    ),
    field(
        "pick_place",
        Shape::Section(PICK_PLACE_SCENE),
        "An object to carry over an obstacle (Sec. IV-C).",
    ),
];

const VALVE_SCENE: &[Field] = &[
    field(
        "center",
        Shape::Quantity,
        "Centre of the wheel, e.g. `[0.75, -1.09, 0.2] m`.",
    ),
    field("axis", Shape::Quantity, "Axis the wheel turns about."),
    field(
        "radius",
        Shape::Quantity,
        "Distance of the handle from the axis.",
    ),
    field(
        "initial_angle",
        Shape::Quantity,
        "Handle angle at the start.",
    ),
    field("goal_angle", Shape::Quantity, "Handle angle to turn to."),
];

const PICK_PLACE_SCENE: &[Field] = &[
    field(
        "object",
        Shape::Quantity,
        "Position of the object on the table.",
    ),
    field("object_yaw", Shape::Quantity, "Yaw of the object."),
    field(
        "obstacle",
        Shape::Quantity,
        "Centre of the obstacle box's top face.",
    ),
    field(
        "obstacle_size",
        Shape::Quantity,
        "Size of the obstacle box, `[x, y, z]`.",
    ),
    field("target", Shape::Quantity, "Position of the target cross."),
];

/// The fields of a table shape, if it has fixed keys.
pub fn fields(shape: &Shape) -> Option<&'static [Field]> {
    match shape {
        Shape::Section(fields) => Some(fields),
        _ => None,
    }
}

/// The key reference as a Markdown table, for the README: one row per key, with the
/// shape of its value and its documentation.
pub fn reference_markdown() -> String {
    let mut out = String::from("| key | value | meaning |\n|---|---|---|\n");
    rows(ROOT, "", &mut out);
    out
}

fn rows(fields: &[Field], prefix: &str, out: &mut String) {
    for field in fields {
        let path = format!("{prefix}{}", field.key);
        let (shape, nested) = describe(&field.shape);
        out.push_str(&format!(
            "| `{path}` | {shape} | {} |\n",
            field.doc.replace('|', "\\|")
        ));
        if let Some((inner, segment)) = nested {
            rows(inner, &format!("{path}.{segment}"), out);
        }
    }
}

/// A shape in words, and the fields under it with the path segment that leads to them.
fn describe(shape: &Shape) -> (String, Option<(&'static [Field], String)>) {
    match shape {
        Shape::Quantity => ("quantity".into(), None),
        Shape::Integer => ("whole number".into(), None),
        Shape::Integers => ("list of whole numbers".into(), None),
        Shape::Name => ("name".into(), None),
        Shape::Choice(options) => (
            options
                .iter()
                .map(|o| format!("`{o}`"))
                .collect::<Vec<_>>()
                .join(" \\| "),
            None,
        ),
        Shape::Space => ("`R1`..`Rn` \\| `quat`".into(), None),
        Shape::Str => ("string".into(), None),
        Shape::Bool => ("`true` \\| `false`".into(), None),
        Shape::Names => ("list of column names".into(), None),
        Shape::Section(fields) => ("table".into(), Some((fields, String::new()))),
        Shape::Map { item, what, .. } => {
            let (item_text, _) = describe(item);
            let placeholder = what.replace(' ', "_").to_uppercase();
            let nested = fields(item).map(|inner| (inner, format!("{placeholder}.")));
            (format!("table of {item_text} by {what} name"), nested)
        }
        Shape::ValueOrMap { value, item, what } => {
            let (value_text, _) = describe(value);
            let (item_text, _) = describe(item);
            (
                format!("{value_text}, or table of {item_text} by {what} name"),
                None,
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(fields: &[Field], path: &str, seen: &mut Vec<String>) {
        let mut keys: Vec<&str> = fields.iter().map(|field| field.key).collect();
        let before = keys.len();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), before, "duplicate key in {path}");
        for field in fields {
            assert!(!field.doc.is_empty(), "{path}.{} has no doc", field.key);
            let here = format!("{path}.{}", field.key);
            seen.push(here.clone());
            match &field.shape {
                Shape::Section(inner) => walk(inner, &here, seen),
                Shape::Map {
                    item: Shape::Section(inner),
                    ..
                } => walk(inner, &here, seen),
                _ => {}
            }
        }
    }

    #[test]
    fn keys_are_unique_and_documented() {
        let mut seen = Vec::new();
        walk(ROOT, "", &mut seen);
        assert!(seen.len() > 40);
    }
}
