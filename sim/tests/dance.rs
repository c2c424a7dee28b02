//! The whole-body dance that stands in for the paper's CMU recording (Sec. IV-A): its shape,
//! determinism, rigid bones, the two subjects, its low dimension and its CSV form.

use nalgebra::DMatrix;
use taskc_sim::dance::{
    self, DanceError, JOINTS, MAX_STEPS, ROWS, SKELETON, Subject, column_names, dance, dance_exact,
    joint_index, subjects, write_csv,
};

/// The number of datapoints of the paper's recording.
const STEPS: usize = 500;

fn position(data: &DMatrix<f64>, joint: usize, step: usize) -> [f64; 3] {
    let row = 1 + 3 * joint;
    [
        data[(row, step)],
        data[(row + 1, step)],
        data[(row + 2, step)],
    ]
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// For every bone and step: measured length minus the subject's scaled length.
fn bone_errors(data: &DMatrix<f64>, subject: &Subject) -> Vec<f64> {
    let mut errors = Vec::new();
    for (joint, bone) in SKELETON.iter().enumerate() {
        let Some(parent) = bone.parent else { continue };
        let expected = bone.length * subject.scale(bone.group);
        for step in 0..data.ncols() {
            let measured = distance(position(data, joint, step), position(data, parent, step));
            errors.push(measured - expected);
        }
    }
    errors
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let mean_a = a.iter().sum::<f64>() / n;
    let mean_b = b.iter().sum::<f64>() / n;
    let mut covariance = 0.0;
    let mut variance_a = 0.0;
    let mut variance_b = 0.0;
    for (x, y) in a.iter().zip(b) {
        covariance += (x - mean_a) * (y - mean_b);
        variance_a += (x - mean_a).powi(2);
        variance_b += (y - mean_b).powi(2);
    }
    covariance / (variance_a * variance_b).sqrt()
}

fn bits(data: &DMatrix<f64>) -> Vec<u64> {
    data.iter().map(|value| value.to_bits()).collect()
}

/// Share of the variance of the 93 position coordinates along each principal component,
/// largest first.
fn variance_shares(data: &DMatrix<f64>) -> Vec<f64> {
    let mut positions = data.rows(1, ROWS - 1).into_owned();
    for mut row in positions.row_iter_mut() {
        let mean = row.mean();
        row.add_scalar_mut(-mean);
    }
    let mut variances: Vec<f64> = positions
        .svd(false, false)
        .singular_values
        .iter()
        .map(|s| s * s)
        .collect();
    variances.sort_by(|a, b| b.total_cmp(a));
    let total: f64 = variances.iter().sum();
    variances.iter().map(|v| v / total).collect()
}

#[test]
fn a_dance_is_time_then_94_finite_coordinates() {
    for subject in subjects() {
        let data = dance(&subject, STEPS, 7).unwrap();
        assert_eq!((data.nrows(), data.ncols()), (94, STEPS));
        assert_eq!(data[(0, 0)], 0.0);
        for step in 1..STEPS {
            assert!(data[(0, step)] > data[(0, step - 1)], "time must increase");
        }
        let duration = data[(0, STEPS - 1)];
        assert!((10.0..12.0).contains(&duration), "{duration} s");
        assert!(data.iter().all(|value| value.is_finite()));
    }
}

#[test]
fn the_skeleton_is_the_cmu_one_with_parents_first() {
    let names: Vec<&str> = SKELETON.iter().map(|bone| bone.name).collect();
    assert_eq!(names.len(), JOINTS);
    assert_eq!(
        names[..6],
        ["root", "lhipjoint", "lfemur", "ltibia", "lfoot", "ltoes"]
    );
    assert_eq!(names[30], "rthumb");
    for (joint, bone) in SKELETON.iter().enumerate().skip(1) {
        let parent = bone.parent.unwrap();
        assert!(parent < joint, "{} comes before its parent", bone.name);
        let norm = bone.direction.iter().map(|d| d * d).sum::<f64>().sqrt();
        assert!(
            (norm - 1.0).abs() < 1e-12,
            "{} direction norm {norm}",
            bone.name
        );
        assert!(bone.length > 0.0);
    }
    assert_eq!(SKELETON[0].parent, None);
    assert_eq!(
        SKELETON[joint_index("lthumb").unwrap()].parent,
        joint_index("lwrist")
    );
}

#[test]
fn the_same_seed_gives_the_same_bits_and_other_seeds_other_dances() {
    let subject = Subject::first();
    let once = dance(&subject, STEPS, 11).unwrap();
    let again = dance(&subject, STEPS, 11).unwrap();
    assert_eq!(bits(&once), bits(&again));
    let other = dance(&subject, STEPS, 12).unwrap();
    let largest_difference = (&once - &other).abs().max();
    assert!(largest_difference > 0.05, "{largest_difference} m");
}

#[test]
fn bones_keep_their_length_exactly_before_noise_and_within_millimetres_after() {
    for subject in subjects() {
        let exact = dance_exact(&subject, STEPS, 3).unwrap();
        let worst = bone_errors(&exact, &subject)
            .iter()
            .fold(0.0f64, |worst, e| worst.max(e.abs()));
        assert!(worst < 1e-9, "{}: {worst:e} m", subject.name);

        let noisy = dance(&subject, STEPS, 3).unwrap();
        let errors = bone_errors(&noisy, &subject);
        let worst = errors.iter().fold(0.0f64, |worst, e| worst.max(e.abs()));
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        // Two joints with 1 mm of noise each: about 1.4 mm along the bone.
        assert!(
            (0.0005..0.002).contains(&rms),
            "{}: rms {rms} m",
            subject.name
        );
        // The noise is bounded by 3.5 mm per coordinate, 12 mm on a bone at the very worst.
        assert!(worst < 0.008, "{}: worst {worst} m", subject.name);
    }
}

#[test]
fn noise_is_added_to_the_exact_dance_and_not_to_time() {
    let subject = Subject::second();
    let exact = dance_exact(&subject, STEPS, 5).unwrap();
    let noisy = dance(&subject, STEPS, 5).unwrap();
    assert_eq!(
        bits(&exact.rows(0, 1).into_owned()),
        bits(&noisy.rows(0, 1).into_owned())
    );
    let largest = (&noisy - &exact).abs().max();
    assert!((0.001..0.0036).contains(&largest), "{largest} m");
}

#[test]
fn the_subjects_have_different_bodies_but_dance_the_same_dance() {
    let [first, second] = subjects();
    let seed = 21;
    let first_data = dance(&first, STEPS, seed).unwrap();
    let second_data = dance(&second, STEPS, seed).unwrap();

    let femur = joint_index("lfemur").unwrap();
    let hip = joint_index("lhipjoint").unwrap();
    let thigh = |data: &DMatrix<f64>| distance(position(data, femur, 0), position(data, hip, 0));
    let ratio = thigh(&first_data) / thigh(&second_data);
    assert!(ratio > 1.08, "femur ratio {ratio}");

    let elbow_row = 1 + 3 * joint_index("lhumerus").unwrap() + 2;
    let heights = |data: &DMatrix<f64>| data.row(elbow_row).iter().copied().collect::<Vec<_>>();
    let same = correlation(&heights(&first_data), &heights(&second_data));
    assert!(same > 0.5, "elbow-height correlation {same}");
    // Other seeds are other dances: on average their elbows do not move together.
    let others: Vec<f64> = (100..120)
        .map(|other_seed| {
            let other = dance(&second, STEPS, other_seed).unwrap();
            correlation(&heights(&first_data), &heights(&other)).abs()
        })
        .collect();
    let other = others.iter().sum::<f64>() / others.len() as f64;
    println!("elbow-height correlation: same dance {same:.3}, other dances {other:.3} on average");
    assert!(other < 0.3, "other dances {other}, same dance {same}");
}

#[test]
fn the_dance_flaps_bends_and_bobs_by_plausible_amounts() {
    let data = dance_exact(&Subject::first(), STEPS, 2).unwrap();
    let range = |joint: &str, axis: usize| {
        let row = data.row(1 + 3 * joint_index(joint).unwrap() + axis);
        row.max() - row.min()
    };
    let elbow_height = range("lhumerus", 2);
    assert!(
        (0.03..0.3).contains(&elbow_height),
        "elbow height range {elbow_height} m"
    );
    let root_height = range("root", 2);
    assert!(
        (0.01..0.1).contains(&root_height),
        "root bob {root_height} m"
    );
    let root_side = range("root", 1);
    assert!((0.01..0.1).contains(&root_side), "root sway {root_side} m");
    // Standing: head well above the pelvis, the feet near the ground, at every step.
    for step in 0..STEPS {
        let head = position(&data, joint_index("head").unwrap(), step)[2];
        let root = position(&data, 0, step)[2];
        let toes = position(&data, joint_index("ltoes").unwrap(), step)[2];
        assert!(head > root + 0.5, "step {step}: head {head}, root {root}");
        assert!(
            (-0.05..0.1).contains(&toes),
            "step {step}: toes at {toes} m"
        );
    }
}

#[test]
fn a_few_principal_components_explain_the_motion() {
    for subject in subjects() {
        let shares = variance_shares(&dance(&subject, STEPS, 9).unwrap());
        let top = |n: usize| shares[..n].iter().sum::<f64>();
        println!(
            "{}: top 5 {:.4}, 6 {:.4}, 7 {:.4}, 8 {:.4}",
            subject.name,
            top(5),
            top(6),
            top(7),
            top(8)
        );
        assert!(top(8) > 0.95, "{}: top 8 explain {}", subject.name, top(8));
        // And it is not trivially one-dimensional.
        assert!(top(1) < 0.9, "{}: top 1 explains {}", subject.name, top(1));
    }
}

#[test]
fn the_csv_reads_back_bit_for_bit() {
    let data = dance(&Subject::second(), 50, 4).unwrap();
    let directory = tempfile::tempdir().unwrap();
    let path = directory.path().join("dance.csv");
    write_csv(&path, &data).unwrap();

    let mut reader = csv::Reader::from_path(&path).unwrap();
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_string)
        .collect();
    assert_eq!(header, column_names());
    assert_eq!(header.len(), 94);
    assert_eq!(header[..4], ["t", "root.x", "root.y", "root.z"]);
    assert_eq!(header[93], "rthumb.z");
    let mut steps = 0;
    for (step, record) in reader.records().enumerate() {
        let record = record.unwrap();
        assert_eq!(record.len(), ROWS);
        for (row, text) in record.iter().enumerate() {
            let value: f64 = text.parse().unwrap();
            assert_eq!(
                value.to_bits(),
                data[(row, step)].to_bits(),
                "row {row}, step {step}"
            );
        }
        steps += 1;
    }
    assert_eq!(steps, 50);
    // Only the file itself is left: the temporary name was renamed.
    assert_eq!(std::fs::read_dir(directory.path()).unwrap().count(), 1);
}

#[test]
fn bad_requests_are_errors_not_panics() {
    let subject = Subject::first();
    assert_eq!(dance(&subject, 0, 0), Err(DanceError::TooFewSteps(0)));
    assert_eq!(dance(&subject, 1, 0), Err(DanceError::TooFewSteps(1)));
    assert_eq!(
        dance_exact(&subject, MAX_STEPS + 1, 0),
        Err(DanceError::TooManySteps(MAX_STEPS + 1))
    );
    assert!(dance(&subject, 2, 0).is_ok());

    let broken = Subject {
        legs: f64::NAN,
        ..Subject::first()
    };
    assert!(matches!(
        dance(&broken, 10, 0),
        Err(DanceError::Measure { what: "legs", .. })
    ));
    let frozen = Subject {
        tempo: 0.0,
        ..Subject::first()
    };
    assert!(matches!(
        dance(&frozen, 10, 0),
        Err(DanceError::Measure { what: "tempo", .. })
    ));
    let early = Subject {
        lead: 5.0,
        ..Subject::first()
    };
    assert!(matches!(dance(&early, 10, 0), Err(DanceError::Lead { .. })));

    let directory = tempfile::tempdir().unwrap();
    let path = directory.path().join("dance.csv");
    assert_eq!(
        write_csv(&path, &DMatrix::zeros(3, 4)),
        Err(DanceError::Rows(3))
    );
    let mut data = dance(&subject, 5, 0).unwrap();
    data[(7, 2)] = f64::NAN;
    assert_eq!(
        write_csv(&path, &data),
        Err(DanceError::NotFinite { row: 7, step: 2 })
    );
    assert!(!path.exists());
    let nowhere = directory.path().join("missing").join("dance.csv");
    let good = dance(&subject, 5, 0).unwrap();
    assert!(matches!(
        write_csv(&nowhere, &good),
        Err(DanceError::Unwritable { .. })
    ));
}

#[test]
fn generating_the_papers_500_steps_is_quick() {
    let start = std::time::Instant::now();
    let data = dance::dance(&Subject::first(), STEPS, 1).unwrap();
    let elapsed = start.elapsed();
    println!("500 steps in {elapsed:?}");
    assert_eq!(data.ncols(), STEPS);
    // Generous, for unoptimised test builds on a busy machine.
    assert!(elapsed.as_secs_f64() < 2.0, "{elapsed:?}");
}

#[test]
fn takes_repeat_the_dance_with_their_own_noise_and_timing() {
    let subject = Subject::first();
    assert_eq!(subject.take(1).unwrap(), subject);
    let second = subject.take(2).unwrap();
    let third = subject.take(3).unwrap();
    assert!((second.lead - subject.lead - dance::TAKE_LEAD).abs() < 1e-15);
    assert!((third.lead - subject.lead + dance::TAKE_LEAD).abs() < 1e-15);
    let one = dance(&subject, STEPS, 0).unwrap();
    let two = dance(&second, STEPS, 0).unwrap();
    // Same body and tempo: the same time stamps and start; a different middle.
    assert_eq!(one.row(0), two.row(0));
    let exact = |s: &Subject| dance_exact(s, STEPS, 0).unwrap();
    assert_eq!(exact(&subject).column(0), exact(&second).column(0));
    let middle = STEPS / 2;
    let apart = (one.column(middle) - two.column(middle)).norm();
    assert!(apart > 0.01, "the takes differ in the middle by {apart} m");
    // The same moves: every coordinate of one take correlates with the other's.
    let row = |data: &DMatrix<f64>, r: usize| data.row(r).iter().copied().collect::<Vec<_>>();
    let mean: f64 = (1..ROWS)
        .map(|r| correlation(&row(&one, r), &row(&two, r)))
        .sum::<f64>()
        / (ROWS - 1) as f64;
    assert!(
        mean > 0.5,
        "the takes' coordinates correlate by {mean} on average"
    );
    assert!(matches!(subject.take(0), Err(DanceError::Take(0))));
    assert!(matches!(
        subject.take(dance::MAX_TAKES + 1),
        Err(DanceError::Take(_))
    ));
}

#[test]
fn a_rounded_csv_reads_back_within_half_its_last_decimal() {
    let data = dance(&Subject::first(), 50, 1).unwrap();
    let text = dance::to_csv_rounded(&data, 4).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), column_names().join(","));
    for (step, line) in lines.enumerate() {
        for (row, value) in line.split(',').enumerate() {
            assert_ne!(value, "-0.0000", "one spelling of zero");
            let read: f64 = value.parse().unwrap();
            assert!((read - data[(row, step)]).abs() <= 0.5e-4 + 1e-12);
        }
    }
    assert!(matches!(
        dance::to_csv_rounded(&data, 0),
        Err(DanceError::Decimals(0))
    ));
}
