//! A float image with bilinear sampling, Gaussian smoothing and the Hessian's
//! saddle response: the pixel arithmetic the corner detector is built on.

use image::GrayImage;

/// Row-major `f32` image.
#[derive(Clone, Debug)]
pub struct FImage {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl FImage {
    pub fn from_gray(img: &GrayImage) -> FImage {
        FImage {
            width: img.width() as usize,
            height: img.height() as usize,
            data: img.as_raw().iter().map(|v| f32::from(*v)).collect(),
        }
    }

    #[inline]
    pub fn at(&self, i: usize, j: usize) -> f32 {
        self.data[j * self.width + i]
    }

    /// Bilinear sample at pixel position `(x, y)` (pixel centres at integers);
    /// `None` outside the image.
    pub fn sample(&self, x: f64, y: f64) -> Option<f64> {
        if !(x >= 0.0 && y >= 0.0) {
            return None;
        }
        let (i, j) = (x.floor() as usize, y.floor() as usize);
        if i + 1 >= self.width || j + 1 >= self.height {
            return None;
        }
        let (fx, fy) = (x - i as f64, y - j as f64);
        let v = |a, b| f64::from(self.at(a, b));
        Some(
            (1.0 - fy) * ((1.0 - fx) * v(i, j) + fx * v(i + 1, j))
                + fy * ((1.0 - fx) * v(i, j + 1) + fx * v(i + 1, j + 1)),
        )
    }

    /// Separable Gaussian smoothing (edges clamped).
    pub fn gaussian(&self, sigma_px: f64) -> FImage {
        let r = (3.0 * sigma_px).ceil().max(1.0) as isize;
        let k: Vec<f32> = {
            let raw: Vec<f64> = (-r..=r)
                .map(|d| (-(d * d) as f64 / (2.0 * sigma_px * sigma_px)).exp())
                .collect();
            let s: f64 = raw.iter().sum();
            raw.iter().map(|v| (v / s) as f32).collect()
        };
        let (w, h) = (self.width as isize, self.height as isize);
        let mut tmp = vec![0f32; self.data.len()];
        for j in 0..h {
            for i in 0..w {
                let mut acc = 0f32;
                for (t, kv) in k.iter().enumerate() {
                    let x = (i + t as isize - r).clamp(0, w - 1);
                    acc += kv * self.data[(j * w + x) as usize];
                }
                tmp[(j * w + i) as usize] = acc;
            }
        }
        let mut out = vec![0f32; self.data.len()];
        for j in 0..h {
            for i in 0..w {
                let mut acc = 0f32;
                for (t, kv) in k.iter().enumerate() {
                    let y = (j + t as isize - r).clamp(0, h - 1);
                    acc += kv * tmp[(y * w + i) as usize];
                }
                out[(j * w + i) as usize] = acc;
            }
        }
        FImage {
            width: self.width,
            height: self.height,
            data: out,
        }
    }

    /// Saddle response `Ixy² − Ixx·Iyy` (minus the Hessian determinant): large and
    /// positive where four squares meet, about zero along straight edges.
    pub fn saddle_response(&self) -> FImage {
        let (w, h) = (self.width, self.height);
        let mut out = vec![0f32; w * h];
        for j in 1..h.saturating_sub(1) {
            for i in 1..w.saturating_sub(1) {
                let c = self.at(i, j);
                let ixx = self.at(i + 1, j) - 2.0 * c + self.at(i - 1, j);
                let iyy = self.at(i, j + 1) - 2.0 * c + self.at(i, j - 1);
                let ixy = (self.at(i + 1, j + 1) - self.at(i + 1, j - 1) - self.at(i - 1, j + 1)
                    + self.at(i - 1, j - 1))
                    / 4.0;
                out[j * w + i] = ixy * ixy - ixx * iyy;
            }
        }
        FImage {
            width: w,
            height: h,
            data: out,
        }
    }

    /// Central-difference gradient images `(gx, gy)`.
    pub fn gradient(&self) -> (FImage, FImage) {
        let (w, h) = (self.width, self.height);
        let mut gx = vec![0f32; w * h];
        let mut gy = vec![0f32; w * h];
        for j in 1..h.saturating_sub(1) {
            for i in 1..w.saturating_sub(1) {
                gx[j * w + i] = (self.at(i + 1, j) - self.at(i - 1, j)) / 2.0;
                gy[j * w + i] = (self.at(i, j + 1) - self.at(i, j - 1)) / 2.0;
            }
        }
        let mk = |data| FImage {
            width: w,
            height: h,
            data,
        };
        (mk(gx), mk(gy))
    }
}
