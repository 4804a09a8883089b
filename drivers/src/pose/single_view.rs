//! Closed-form pose of the pen from one station, with no prior: the station acts as a
//! pinhole camera whose image coordinates are `(tan azimuth, tan elevation)`.
//!
//! - Six or more sensors that are not coplanar: direct linear transform (DLT).
//! - Four or more coplanar sensors (the lighthouse deck): homography of the sensor plane.
//!   A plane seen from far away has two nearly equally good poses (mirrored about the line
//!   of sight); both are returned and the caller keeps the one with the smaller residual
//!   after refinement.
//!
//! The solutions are rough starts for [`crate::pose::pose_refine`]; points are normalised
//! (Hartley) for conditioning. Nothing here allocates.

use base::frames::Pose;
use nalgebra::{
    Matrix3, Point3, Rotation3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3,
};

/// A sensor position (m, pen frame) and its `[azimuth, elevation]` seen by the station (rad).
pub(crate) type SensorView = (Vector3<f64>, [f64; 2]);

/// Camera axes (x right, y down, z forward) from the station's (x forward, y left, z up)
/// image convention: camera `(x, y, z)` = station `(y, z, x)`.
fn station_from_camera() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0))
}

fn image_point(angles: [f64; 2]) -> [f64; 2] {
    [angles[0].tan(), angles[1].tan()]
}

/// Centroid and scale that bring points to mean distance √dim from the origin.
fn normaliser<const D: usize>(
    points: impl Iterator<Item = SVector<f64, D>> + Clone,
) -> (SVector<f64, D>, f64) {
    let (mut centroid, mut n) = (SVector::<f64, D>::zeros(), 0.0);
    for p in points.clone() {
        centroid += p;
        n += 1.0;
    }
    centroid /= n;
    let mean_distance = points.map(|p| (p - centroid).norm()).sum::<f64>() / n;
    let scale = if mean_distance > 0.0 {
        (D as f64).sqrt() / mean_distance
    } else {
        1.0
    };
    (centroid, scale)
}

/// Index of the smallest value.
fn smallest(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate() {
        if *v < values[best] {
            best = i;
        }
    }
    best
}

/// The rotation closest to `m` (polar decomposition), with its mean scale.
fn closest_rotation(m: &Matrix3<f64>) -> Option<(Rotation3<f64>, f64)> {
    let svd = m.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let rotation = u * v_t;
    if rotation.determinant() < 0.0 {
        return None;
    }
    Some((
        Rotation3::from_matrix_unchecked(rotation),
        svd.singular_values.mean(),
    ))
}

fn pose(rotation: Rotation3<f64>, translation: Vector3<f64>) -> Pose {
    Pose::from_parts(
        Translation3::from(translation),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

/// `station_from_pen` by DLT from six or more non-coplanar sensors; `None` when there are
/// fewer or the linear system is degenerate.
pub(crate) fn station_from_pen_dlt<I>(views: I) -> Option<Pose>
where
    I: Iterator<Item = SensorView> + Clone,
{
    if views.clone().count() < 6 {
        return None;
    }
    let (object_centre, object_scale) = normaliser(views.clone().map(|(s, _)| s));
    let (image_centre, image_scale) = normaliser(
        views
            .clone()
            .map(|(_, a)| nalgebra::Vector2::from(image_point(a))),
    );
    let mut ata = SMatrix::<f64, 12, 12>::zeros();
    for (s, a) in views.clone() {
        let x = (s - object_centre) * object_scale;
        let [u, v] = image_point(a);
        let (u, v) = (
            (u - image_centre.x) * image_scale,
            (v - image_centre.y) * image_scale,
        );
        let rows = [
            [
                x.x,
                x.y,
                x.z,
                1.0,
                0.0,
                0.0,
                0.0,
                0.0,
                -u * x.x,
                -u * x.y,
                -u * x.z,
                -u,
            ],
            [
                0.0,
                0.0,
                0.0,
                0.0,
                x.x,
                x.y,
                x.z,
                1.0,
                -v * x.x,
                -v * x.y,
                -v * x.z,
                -v,
            ],
        ];
        for row in rows {
            let row = SVector::<f64, 12>::from(row);
            ata += row * row.transpose();
        }
    }
    let eigen = ata.symmetric_eigen();
    let p = eigen
        .eigenvectors
        .column(smallest(eigen.eigenvalues.as_slice()))
        .into_owned();
    // Undo the normalisations: P = T_image⁻¹ · P̂ · T_object.
    let p_hat = SMatrix::<f64, 3, 4>::from_row_slice(p.as_slice());
    let t_image_inv = image_denormaliser(&image_centre, image_scale);
    let mut t_object = SMatrix::<f64, 4, 4>::identity() * object_scale;
    t_object[(3, 3)] = 1.0;
    for i in 0..3 {
        t_object[(i, 3)] = -object_scale * object_centre[i];
    }
    let mut projection = t_image_inv * p_hat * t_object;
    if projection.fixed_view::<3, 3>(0, 0).determinant() < 0.0 {
        projection = -projection;
    }
    let (rotation, scale) = closest_rotation(&projection.fixed_view::<3, 3>(0, 0).into_owned())?;
    let positive = scale > 0.0;
    if !positive {
        return None;
    }
    let translation = projection.column(3).into_owned() / scale;
    let camera_from_pen = pose(rotation, translation);
    Some(Pose::from_parts(Translation3::identity(), station_rotation()) * camera_from_pen)
}

fn station_rotation() -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&station_from_camera())
}

/// The two candidate `station_from_pen` poses from four or more coplanar sensors (the
/// homography of their plane and its mirror about the line of sight); `None` when there are
/// fewer or the sensors are not (nearly) coplanar to within 1 mm.
pub(crate) fn station_from_pen_planar<I>(views: I) -> Option<[Pose; 2]>
where
    I: Iterator<Item = SensorView> + Clone,
{
    if views.clone().count() < 4 {
        return None;
    }
    // The sensors' plane: centroid and principal axes.
    let (centroid, scatter, n) = centroid_and_scatter(views.clone().map(|(s, _)| Point3::from(s)))?;
    let eigen = scatter.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| {
        eigen.eigenvalues[b]
            .partial_cmp(&eigen.eigenvalues[a])
            .unwrap_or(core::cmp::Ordering::Equal)
    });
    if (eigen.eigenvalues[order[2]] / n).max(0.0).sqrt() > 1e-3 {
        return None;
    }
    let e1: Vector3<f64> = eigen.eigenvectors.column(order[0]).into_owned();
    let e2: Vector3<f64> = eigen.eigenvectors.column(order[1]).into_owned();
    let e3 = e1.cross(&e2);
    // plane_from_pen maps pen coordinates onto the plane's (e1, e2, e3) axes at the centroid.
    let pen_from_plane = pose(Rotation3::from_basis_unchecked(&[e1, e2, e3]), centroid);
    let plane_xy =
        |s: Vector3<f64>| nalgebra::Vector2::new((s - centroid).dot(&e1), (s - centroid).dot(&e2));
    let (object_centre, object_scale) = normaliser(views.clone().map(|(s, _)| plane_xy(s)));
    let (image_centre, image_scale) = normaliser(
        views
            .clone()
            .map(|(_, a)| nalgebra::Vector2::from(image_point(a))),
    );
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (s, a) in views {
        let x = (plane_xy(s) - object_centre) * object_scale;
        let [u, v] = image_point(a);
        let (u, v) = (
            (u - image_centre.x) * image_scale,
            (v - image_centre.y) * image_scale,
        );
        let rows = [
            [x.x, x.y, 1.0, 0.0, 0.0, 0.0, -u * x.x, -u * x.y, -u],
            [0.0, 0.0, 0.0, x.x, x.y, 1.0, -v * x.x, -v * x.y, -v],
        ];
        for row in rows {
            let row = SVector::<f64, 9>::from(row);
            ata += row * row.transpose();
        }
    }
    let eigen = ata.symmetric_eigen();
    let null = eigen
        .eigenvectors
        .column(smallest(eigen.eigenvalues.as_slice()))
        .into_owned();
    let h_hat = Matrix3::from_row_slice(null.as_slice());
    let t_image_inv = image_denormaliser(&image_centre, image_scale);
    let t_object = Matrix3::new(
        object_scale,
        0.0,
        -object_scale * object_centre.x,
        0.0,
        object_scale,
        -object_scale * object_centre.y,
        0.0,
        0.0,
        1.0,
    );
    let mut h = t_image_inv * h_hat * t_object;
    let (h1, h2) = (h.column(0).into_owned(), h.column(1).into_owned());
    let lambda = 0.5 * (h1.norm() + h2.norm());
    let positive = lambda > 0.0;
    if !positive {
        return None;
    }
    if h[(2, 2)] < 0.0 {
        h = -h;
    }
    let (r1, r2) = (h.column(0) / lambda, h.column(1) / lambda);
    let r3 = r1.cross(&r2);
    let (rotation, _) = closest_rotation(&Matrix3::from_columns(&[r1, r2, r3]))?;
    let translation: Vector3<f64> = h.column(2) / lambda;
    let camera_from_plane = pose(rotation, translation);
    let station = Pose::from_parts(Translation3::identity(), station_rotation());
    let station_from_pen = station * camera_from_plane * pen_from_plane.inverse();
    Some([
        station_from_pen,
        mirrored(&station_from_pen, &Point3::from(centroid), &e3),
    ])
}

/// The mirror of a flat pen's pose about the line of sight: the pose that, seen from far
/// away, projects the sensor plane (centre and unit normal in the pen frame) almost exactly
/// as `station_from_pen` does. The plane's centre stays where it is; its normal is
/// reflected about the direction from the station to that centre.
pub(crate) fn mirrored(
    station_from_pen: &Pose,
    centre_in_pen: &Point3<f64>,
    normal_in_pen: &Vector3<f64>,
) -> Pose {
    let centre = station_from_pen * centre_in_pen;
    let normal = station_from_pen.rotation * normal_in_pen;
    let sight = centre.coords.normalize();
    let mirrored_normal = 2.0 * normal.dot(&sight) * sight - normal;
    let turn = UnitQuaternion::rotation_between(&normal, &mirrored_normal)
        .unwrap_or_else(UnitQuaternion::identity);
    let about_centre = Pose::from_parts(Translation3::from(centre.coords), turn)
        * Pose::from_parts(
            Translation3::from(-centre.coords),
            UnitQuaternion::identity(),
        );
    about_centre * station_from_pen
}

/// Centroid, scatter matrix `Σ (p − c)(p − c)ᵀ` and count of points; `None` for none.
fn centroid_and_scatter(
    points: impl Iterator<Item = Point3<f64>> + Clone,
) -> Option<(Vector3<f64>, Matrix3<f64>, f64)> {
    let (mut centroid, mut n) = (Vector3::zeros(), 0.0);
    for p in points.clone() {
        centroid += p.coords;
        n += 1.0;
    }
    if n == 0.0 {
        return None;
    }
    centroid /= n;
    let mut scatter = Matrix3::zeros();
    for p in points {
        scatter += (p.coords - centroid) * (p.coords - centroid).transpose();
    }
    Some((centroid, scatter, n))
}

/// `T_image⁻¹`: undoes the image normalisation `(x − centre) · scale` in homogeneous form.
fn image_denormaliser(centre: &nalgebra::Vector2<f64>, scale: f64) -> Matrix3<f64> {
    Matrix3::new(
        1.0 / scale,
        0.0,
        centre.x,
        0.0,
        1.0 / scale,
        centre.y,
        0.0,
        0.0,
        1.0,
    )
}

/// Centre and unit normal of the best plane through points (m); `None` for fewer than three.
pub(crate) fn plane_of(
    points: impl Iterator<Item = Point3<f64>> + Clone,
) -> Option<(Point3<f64>, Vector3<f64>)> {
    let (centroid, scatter, n) = centroid_and_scatter(points)?;
    if n < 3.0 {
        return None;
    }
    let eigen = scatter.symmetric_eigen();
    let normal = eigen
        .eigenvectors
        .column(smallest(eigen.eigenvalues.as_slice()))
        .into_owned();
    Some((Point3::from(centroid), normal))
}

/// Whether points are coplanar to within `tolerance_m` (RMS distance from their best plane).
pub(crate) fn coplanar(
    points: impl Iterator<Item = Point3<f64>> + Clone,
    tolerance_m: f64,
) -> bool {
    let Some((_, scatter, n)) = centroid_and_scatter(points).filter(|(_, _, n)| *n >= 4.0) else {
        return true;
    };
    let smallest = scatter.symmetric_eigenvalues().min();
    (smallest.max(0.0) / n).sqrt() <= tolerance_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use base::frames::look_at_x_forward;

    fn views(station_from_pen: &Pose, sensors: &[Vector3<f64>]) -> Vec<SensorView> {
        sensors
            .iter()
            .map(|s| {
                let p = station_from_pen * Point3::from(*s);
                (*s, [p.y.atan2(p.x), p.z.atan2(p.x)])
            })
            .collect()
    }

    #[test]
    fn dlt_recovers_a_non_coplanar_pen() {
        let sensors = [
            Vector3::new(0.02, 0.0, 0.0),
            Vector3::new(-0.02, 0.01, 0.0),
            Vector3::new(0.0, -0.02, 0.01),
            Vector3::new(0.0, 0.02, 0.03),
            Vector3::new(0.01, 0.0, -0.02),
            Vector3::new(-0.01, -0.01, 0.04),
        ];
        let tracker_from_station =
            look_at_x_forward(Point3::new(2.0, 1.0, 2.0), Point3::origin(), Vector3::z());
        let tracker_from_pen = Pose::new(Vector3::new(0.1, 0.0, 0.1), Vector3::new(0.3, 0.2, 0.1));
        let station_from_pen = tracker_from_station.inverse() * tracker_from_pen;
        let v = views(&station_from_pen, &sensors);
        let found = station_from_pen_dlt(v.iter().copied()).unwrap();
        assert!((found.translation.vector - station_from_pen.translation.vector).norm() < 1e-6);
        assert!(found.rotation.angle_to(&station_from_pen.rotation) < 1e-5);
        assert!(!coplanar(sensors.iter().map(|s| Point3::from(*s)), 1e-3));
        assert!(station_from_pen_planar(v.iter().copied()).is_none());
    }

    #[test]
    fn homography_recovers_the_deck_among_its_two_poses() {
        let deck = [
            Vector3::new(-0.015, 0.0075, 0.0),
            Vector3::new(-0.015, -0.0075, 0.0),
            Vector3::new(0.015, 0.0075, 0.0),
            Vector3::new(0.015, -0.0075, 0.0),
        ];
        let tracker_from_station =
            look_at_x_forward(Point3::new(2.0, 1.0, 2.0), Point3::origin(), Vector3::z());
        let station_from_pen = tracker_from_station.inverse();
        let v = views(&station_from_pen, &deck);
        let [a, b] = station_from_pen_planar(v.iter().copied()).unwrap();
        for p in [a, b] {
            let error = (p.translation.vector - station_from_pen.translation.vector).norm();
            assert!(error < 1e-6, "{error}");
        }
        let best = [a, b]
            .into_iter()
            .map(|p| p.rotation.angle_to(&station_from_pen.rotation))
            .fold(f64::INFINITY, f64::min);
        assert!(best < 1e-6, "{best}");
        assert!(coplanar(deck.iter().map(|s| Point3::from(*s)), 1e-3));
        assert!(station_from_pen_dlt(v.iter().copied()).is_none());
    }
}
