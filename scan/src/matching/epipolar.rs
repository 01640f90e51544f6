//! Fast epipolar geometry for matching: per-camera undistortion maps (exact at
//! pixel centres, linear along rows in between) and epipolar lines in the right
//! camera's normalised plane.

use nalgebra::{Matrix3, Point2, Vector2, Vector3};

use crate::rig::{Camera, Rig};

/// Normalised (undistorted) coordinates of every pixel centre of a camera.
#[derive(Clone, Debug)]
pub struct UndistortMap {
    pub width: usize,
    pub height: usize,
    map: Vec<[f64; 2]>,
}

impl UndistortMap {
    /// `map` when given (a caller that reuses the grid's undistortion), else a
    /// new map of `camera`.
    pub fn given_or_new<'a>(
        map: Option<&'a UndistortMap>,
        camera: &Camera,
    ) -> std::borrow::Cow<'a, UndistortMap> {
        match map {
            Some(m) => std::borrow::Cow::Borrowed(m),
            None => std::borrow::Cow::Owned(UndistortMap::new(camera)),
        }
    }

    pub fn new(camera: &Camera) -> UndistortMap {
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let map = (0..w * h)
            .map(|i| {
                let px = Point2::new((i % w) as f64, (i / w) as f64);
                camera
                    .normalised_from_pixel(px)
                    .map_or([f64::NAN; 2], |n| [n.x, n.y])
            })
            .collect();
        UndistortMap {
            width: w,
            height: h,
            map,
        }
    }

    /// Normalised coordinates of pixel centre `(x, y)`.
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> Vector2<f64> {
        let m = self.map[y * self.width + x];
        Vector2::new(m[0], m[1])
    }

    /// Normalised coordinates of sub-pixel column `x` in integer row `y`
    /// (linear between pixel centres; error ≪ 1e-4 px for lens distortion).
    #[inline]
    pub fn at_row(&self, x: f64, y: usize) -> Option<Vector2<f64>> {
        if x.is_nan() || x < 0.0 || y >= self.height {
            return None;
        }
        let i = (x.floor() as usize).min(self.width.saturating_sub(2));
        let t = x - i as f64;
        let a = self.map[y * self.width + i];
        let b = self.map[y * self.width + (i + 1).min(self.width - 1)];
        let v = Vector2::new(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
        v.x.is_finite().then_some(v)
    }
}

/// The [`UndistortMap`] of the last camera asked for, rebuilt only when the
/// camera changes: a node that triangulates scan after scan with one rig builds
/// it once, not per scan.
///
/// ```
/// use scan::matching::CachedUndistortMap;
/// let rig = scan::rig::Rig::table1().scaled(0.05);
/// let mut cache = CachedUndistortMap::default();
/// let first: *const _ = cache.get(&rig.left);
/// assert!(std::ptr::eq(first, cache.get(&rig.left)), "same camera: not rebuilt");
/// assert_eq!(cache.get(&rig.right).width, rig.right.width_px as usize);
/// ```
#[derive(Clone, Debug, Default)]
pub struct CachedUndistortMap {
    cached: Option<(Camera, UndistortMap)>,
}

impl CachedUndistortMap {
    /// The undistortion of `camera`, from the cache when it was the last one.
    pub fn get(&mut self, camera: &Camera) -> &UndistortMap {
        if self.cached.as_ref().is_some_and(|(c, _)| c != camera) {
            self.cached = None;
        }
        &self
            .cached
            .get_or_insert_with(|| (camera.clone(), UndistortMap::new(camera)))
            .1
    }
}

/// What the matchers need of the rig.
#[derive(Clone, Debug)]
pub struct EpipolarGeometry {
    pub essential: Matrix3<f64>,
    pub left_map: UndistortMap,
    pub right_map: UndistortMap,
    pub right: Camera,
}

impl EpipolarGeometry {
    pub fn new(rig: &Rig) -> EpipolarGeometry {
        EpipolarGeometry {
            essential: rig.stereo().essential(),
            left_map: UndistortMap::new(&rig.left),
            right_map: UndistortMap::new(&rig.right),
            right: rig.right.clone(),
        }
    }

    /// Epipolar line `(a, b, c)` in the right normalised plane of a left normalised point.
    #[inline]
    pub fn line(&self, left_n: Vector2<f64>) -> Vector3<f64> {
        self.essential * Vector3::new(left_n.x, left_n.y, 1.0)
    }

    /// Right (distorted) pixel of the point on epipolar line `l` with normalised x = `xn`.
    #[inline]
    pub fn right_pixel_on_line(&self, l: &Vector3<f64>, xn: f64) -> Point2<f64> {
        let yn = -(l.x * xn + l.z) / l.y;
        self.right.pixel_from_normalised(Vector2::new(xn, yn))
    }
}
