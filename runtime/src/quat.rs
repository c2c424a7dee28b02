//! Unit quaternions as `[w, x, y, z]`, the convention of the task files and of the paper's
//! data.

use nalgebra::{Matrix3, Matrix4, UnitQuaternion};

pub type Quat = [f64; 4];

pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// How far from 1 the norm of a quaternion may be, wherever one is read (a task file's
/// constant pose, a demonstration's column, a model file); within it, the quaternion is
/// taken as unit and normalised. Recorded data is written with a few digits (the paper's
/// valve recordings have norms within 2e-4 of 1).
pub const UNIT_TOLERANCE: f64 = 1e-3;

/// The quaternion of roll, pitch and yaw about the fixed x, y and z axes:
/// `R = Rz(yaw) Ry(pitch) Rx(roll)`, the convention of ROS and URDF.
pub fn from_rpy(roll: f64, pitch: f64, yaw: f64) -> Quat {
    let (sr, cr) = (roll / 2.0).sin_cos();
    let (sp, cp) = (pitch / 2.0).sin_cos();
    let (sy, cy) = (yaw / 2.0).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// The Hamilton product `a b`.
pub fn multiply(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

pub fn conjugate(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

pub fn dot(a: Quat, b: Quat) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

pub fn norm(q: Quat) -> f64 {
    dot(q, q).sqrt()
}

/// `q / |q|`; the identity for a zero quaternion, which has no direction to keep.
pub fn normalize(q: Quat) -> Quat {
    let n = norm(q);
    if n > 0.0 && n.is_finite() {
        q.map(|c| c / n)
    } else {
        IDENTITY
    }
}

/// The left-multiplication matrix E of Eq. 20: `E(q) p = q p` for every quaternion p,
/// `[w -x -y -z; x w -z y; y z w -x; z -y x w]`. It is orthogonal when q is a unit quaternion.
pub fn left_matrix(q: Quat) -> Matrix4<f64> {
    let [w, x, y, z] = q;
    Matrix4::new(w, -x, -y, -z, x, w, -z, y, y, z, w, -x, z, -y, x, w)
}

/// The rotation matrix R of a unit quaternion.
pub fn rotation_matrix(q: Quat) -> Matrix3<f64> {
    let [w, x, y, z] = q;
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// The `[w, x, y, z]` coefficients of a nalgebra rotation.
pub fn from_unit(rotation: &UnitQuaternion<f64>) -> Quat {
    let q = rotation.quaternion();
    [q.w, q.i, q.j, q.k]
}

/// The angle between two orientations (rad), whatever the quaternions' signs.
pub fn angle_between(a: Quat, b: Quat) -> f64 {
    2.0 * dot(normalize(a), normalize(b)).abs().min(1.0).acos()
}

/// Spherical linear interpolation from `a` (t = 0) to `b` (t = 1), along the shorter arc.
pub fn slerp(a: Quat, b: Quat, t: f64) -> Quat {
    let mut cos = dot(a, b);
    let b = if cos < 0.0 {
        cos = -cos;
        b.map(|c| -c)
    } else {
        b
    };
    if cos > 1.0 - 1e-12 {
        let mixed = [0, 1, 2, 3].map(|i| a[i] + t * (b[i] - a[i]));
        return normalize(mixed);
    }
    let angle = cos.clamp(-1.0, 1.0).acos();
    let (wa, wb) = (
        ((1.0 - t) * angle).sin() / angle.sin(),
        (t * angle).sin() / angle.sin(),
    );
    normalize([0, 1, 2, 3].map(|i| wa * a[i] + wb * b[i]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector4};
    use proptest::prelude::*;

    #[test]
    fn rpy_of_a_pure_yaw_is_a_rotation_about_z() {
        let q = from_rpy(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let half = std::f64::consts::FRAC_1_SQRT_2;
        for (got, want) in q.iter().zip([half, 0.0, 0.0, half]) {
            assert!((got - want).abs() < 1e-15);
        }
    }

    #[test]
    fn rpy_composes_as_z_y_x() {
        // Against the product qz * qy * qx of the three elementary rotations.
        let (roll, pitch, yaw) = (0.3_f64, -0.7_f64, 1.9_f64);
        let qx = [(roll / 2.0).cos(), (roll / 2.0).sin(), 0.0, 0.0];
        let qy = [(pitch / 2.0).cos(), 0.0, (pitch / 2.0).sin(), 0.0];
        let qz = [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()];
        let product = multiply(multiply(qz, qy), qx);
        for (got, want) in from_rpy(roll, pitch, yaw).iter().zip(product) {
            assert!((got - want).abs() < 1e-15);
        }
        // And against nalgebra's Euler angles, the same convention.
        let theirs = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
        let theirs = [theirs.w, theirs.i, theirs.j, theirs.k];
        for (got, want) in from_rpy(roll, pitch, yaw).iter().zip(theirs) {
            assert!((got - want).abs() < 1e-15);
        }
    }

    fn unit() -> impl Strategy<Value = Quat> {
        proptest::array::uniform4(-1.0..1.0f64)
            .prop_filter("not near zero", |q| norm(*q) > 0.1)
            .prop_map(normalize)
    }

    fn to_nalgebra(q: Quat) -> UnitQuaternion<f64> {
        UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
    }

    proptest! {
        #[test]
        fn left_matrix_is_the_product(a in unit(), b in unit()) {
            let by_matrix = left_matrix(a) * Vector4::from(b);
            let product = multiply(a, b);
            for i in 0..4 {
                prop_assert!((by_matrix[i] - product[i]).abs() < 1e-14);
            }
        }

        #[test]
        fn left_matrix_is_orthogonal(q in unit()) {
            let e = left_matrix(q);
            prop_assert!((e.transpose() * e - Matrix4::identity()).norm() < 1e-14);
        }

        #[test]
        fn product_and_rotation_agree_with_nalgebra(a in unit(), b in unit(), v in proptest::array::uniform3(-2.0..2.0f64)) {
            let ours = multiply(a, b);
            let theirs = to_nalgebra(a) * to_nalgebra(b);
            let theirs = [theirs.w, theirs.i, theirs.j, theirs.k];
            prop_assert!((dot(ours, theirs).abs() - 1.0).abs() < 1e-12);
            let rotated = rotation_matrix(a) * Vector3::from(v);
            let expected = to_nalgebra(a) * Vector3::from(v);
            prop_assert!((rotated - expected).norm() < 1e-12);
        }

        #[test]
        fn slerp_ends_at_its_ends(a in unit(), b in unit()) {
            prop_assert!(dot(slerp(a, b, 0.0), a).abs() > 1.0 - 1e-9);
            prop_assert!(dot(slerp(a, b, 1.0), b).abs() > 1.0 - 1e-9);
        }
    }
}
