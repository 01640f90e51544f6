//! Physical parameters of the simulator. Every value is documented with its unit;
//! `docs/simulator.md` lists the defaults and why they are plausible for the rig.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Renderer parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// Camera supersampling per pixel axis (S×S rays per pixel), 1–4.
    pub supersample: u32,
    /// Width of the projected line, projector pixels (one lit column = 1.0).
    pub stripe_width_proj_px: f64,
    /// Residual blur of the projector lens at best focus (Gaussian sigma), projector pixels.
    pub projector_blur_proj_px: f64,
    /// Projector lens f-number (defocus of the line away from the focus distance).
    pub projector_f_number: f64,
    /// Distance the projector is focused at, metres.
    pub projector_focus_m: f64,
    /// Focal length of the projector lens, millimetres (with the projector's focal
    /// length in pixels it gives the modulator pitch: 8.64 mm / 1600 px = 5.4 µm).
    pub projector_focal_length_mm: f64,
    /// Number of line positions; 0 = half the projector width (640 at full size).
    pub line_positions: u32,
    /// Step between line positions, projector columns.
    pub line_step_proj_px: f64,
    /// Signal (DN) of a white Lambertian surface facing the projector at the
    /// reference distance, fully inside the line.
    pub line_peak_dn: f64,
    /// Reference distance for `line_peak_dn`, metres (irradiance falls as 1/r²).
    pub reference_distance_m: f64,
    /// Uniform ambient light as a fraction of the line's peak irradiance.
    pub ambient_fraction: f64,
    /// Sensor full-well capacity, electrons (maps to 255 DN).
    pub full_well_e: f64,
    /// Read noise, electrons RMS.
    pub read_noise_e: f64,
    /// Sensor noise on (shot + read); off gives noiseless images for tests.
    pub noise: bool,
    /// Extra Gaussian blur added to the optics' (diffraction + defocus), camera pixels.
    pub extra_blur_px: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            supersample: 2,
            stripe_width_proj_px: 1.0,
            projector_blur_proj_px: 0.6,
            projector_f_number: 1.7,
            projector_focus_m: 0.7,
            projector_focal_length_mm: 8.64,
            line_positions: 0,
            line_step_proj_px: 1.0,
            line_peak_dn: 200.0,
            reference_distance_m: 0.7,
            ambient_fraction: 0.03,
            full_well_e: 10_000.0,
            read_noise_e: 8.0,
            noise: true,
            extra_blur_px: 0.0,
            seed: 0,
        }
    }
}

impl SimParams {
    /// Checks every field's range; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let bad =
            |f: &str, why: String| Err(Error::invalid(format!("simulator parameter `{f}`"), why));
        if !(1..=4).contains(&self.supersample) {
            return bad(
                "supersample",
                format!("must be 1–4, got {}", self.supersample),
            );
        }
        for (f, v, lo, hi) in [
            (
                "stripe_width_proj_px",
                self.stripe_width_proj_px,
                0.05,
                50.0,
            ),
            (
                "projector_blur_proj_px",
                self.projector_blur_proj_px,
                0.01,
                20.0,
            ),
            ("projector_f_number", self.projector_f_number, 0.5, 64.0),
            ("projector_focus_m", self.projector_focus_m, 0.05, 100.0),
            (
                "projector_focal_length_mm",
                self.projector_focal_length_mm,
                1.0,
                200.0,
            ),
            ("line_step_proj_px", self.line_step_proj_px, 0.01, 100.0),
            ("line_peak_dn", self.line_peak_dn, 1.0, 1000.0),
            (
                "reference_distance_m",
                self.reference_distance_m,
                0.01,
                100.0,
            ),
            ("ambient_fraction", self.ambient_fraction, 0.0, 10.0),
            ("full_well_e", self.full_well_e, 100.0, 1e7),
            ("read_noise_e", self.read_noise_e, 0.0, 1e4),
            ("extra_blur_px", self.extra_blur_px, 0.0, 3.0),
        ] {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return bad(f, format!("must be in [{lo}, {hi}], got {v}"));
            }
        }
        Ok(())
    }

    /// Blur of the projected line (Gaussian sigma, projector pixels) on a surface at
    /// `depth_m` along the projector axis: lens residual combined with defocus
    /// (disc c = f² |d − s| / (N (s − f) d) on the modulator, σ = c / 4), where
    /// `focal_px` is the projector focal length in pixels (so the modulator pitch,
    /// and with it the blur in pixels, follows a scaled rig).
    pub fn projector_sigma_px(&self, depth_m: f64, focal_px: f64) -> f64 {
        let f_mm = self.projector_focal_length_mm;
        let pitch_um = f_mm * 1e3 / focal_px;
        let s_mm = self.projector_focus_m * 1e3;
        let d_mm = (depth_m * 1e3).max(f_mm * 1.01);
        let coc_um = f_mm * f_mm / (self.projector_f_number * (s_mm - f_mm)) * (d_mm - s_mm).abs()
            / d_mm
            * 1e3;
        self.projector_blur_proj_px.hypot(coc_um / 4.0 / pitch_um)
    }

    /// Conversion gain, electrons per DN.
    pub fn electrons_per_dn(&self) -> f64 {
        self.full_well_e / 255.0
    }
}
