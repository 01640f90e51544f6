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
    // Effects of a real scanner (`docs/simulator.md`, "Effects"); every one is off by
    // default, and `crate::sim::Effect` names them with their `field` values.
    /// Subsurface scattering: mean free path of light in the material, millimetres
    /// (0 = an opaque surface). Light scattered many times leaves the surface
    /// spread laterally by about this length, the same for both cameras; light
    /// scattered once leaves from below the surface, so each camera sees it shifted
    /// along its own ray.
    pub subsurface_mm: f64,
    /// Share of the subsurface light that leaves after a single scattering, 0–1.
    pub subsurface_single_fraction: f64,
    /// One bounce of interreflection: rays cast per camera pixel into its
    /// hemisphere (0 = off).
    pub interreflection_rays: u32,
    /// Speckle contrast of the line's light on the sensor (std / mean; 0 = an
    /// incoherent source).
    pub speckle_contrast: f64,
    /// Line displacement over which the speckle of one pixel decorrelates,
    /// projector pixels.
    pub speckle_decorrelation_proj_px: f64,
    /// Photo-response non-uniformity: per-pixel gain, fraction RMS.
    pub prnu_fraction: f64,
    /// Dark-signal non-uniformity (fixed-pattern offset), DN RMS.
    pub dsnu_dn: f64,
    /// Black level (pedestal) the sensor adds to every pixel, DN.
    pub black_level_dn: f64,
    /// Vibration of the part during the sweep: amplitude, millimetres.
    pub vibration_mm: f64,
    /// Vibration frequency, hertz.
    pub vibration_hz: f64,
    /// Steady drift of the part during the sweep (a conveyor not quite stopped),
    /// millimetres per second; the part is at its ground-truth pose mid-sweep.
    pub drift_mm_per_s: f64,
    /// Direction of vibration and drift in the rig frame (normalised when used).
    pub motion_direction_rig: [f64; 3],
    /// Camera frame rate, frames per second (times the motion).
    pub frame_rate_hz: f64,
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
            subsurface_mm: 0.0,
            subsurface_single_fraction: 0.2,
            interreflection_rays: 0,
            speckle_contrast: 0.0,
            speckle_decorrelation_proj_px: 1.0,
            prnu_fraction: 0.0,
            dsnu_dn: 0.0,
            black_level_dn: 0.0,
            vibration_mm: 0.0,
            vibration_hz: 12.0,
            drift_mm_per_s: 0.0,
            motion_direction_rig: [0.0, 0.0, 1.0],
            frame_rate_hz: 120.0,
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
            ("subsurface_mm", self.subsurface_mm, 0.0, 5.0),
            (
                "subsurface_single_fraction",
                self.subsurface_single_fraction,
                0.0,
                1.0,
            ),
            ("speckle_contrast", self.speckle_contrast, 0.0, 1.0),
            (
                "speckle_decorrelation_proj_px",
                self.speckle_decorrelation_proj_px,
                0.05,
                100.0,
            ),
            ("prnu_fraction", self.prnu_fraction, 0.0, 0.2),
            ("dsnu_dn", self.dsnu_dn, 0.0, 20.0),
            ("black_level_dn", self.black_level_dn, 0.0, 64.0),
            // The motion is applied to first order (the part's surface slides along
            // each camera ray), which holds for displacements well under the
            // surface's radius of curvature.
            ("vibration_mm", self.vibration_mm, 0.0, 1.0),
            ("vibration_hz", self.vibration_hz, 0.0, 10_000.0),
            ("drift_mm_per_s", self.drift_mm_per_s, -10.0, 10.0),
            ("frame_rate_hz", self.frame_rate_hz, 0.1, 100_000.0),
        ] {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return bad(f, format!("must be in [{lo}, {hi}], got {v}"));
            }
        }
        if self.interreflection_rays > 256 {
            return bad(
                "interreflection_rays",
                format!("must be 0–256, got {}", self.interreflection_rays),
            );
        }
        let dir = self.motion_direction_rig;
        let norm = dir.iter().map(|c| c * c).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 1e-9) {
            return bad(
                "motion_direction_rig",
                format!("must be a non-zero finite vector, got {dir:?}"),
            );
        }
        Ok(())
    }

    /// Checks that the drift keeps the part within 1 mm of its pose over a sweep of
    /// `frames` frames (the first-order motion model's range).
    pub fn validate_sweep(&self, frames: usize) -> Result<()> {
        let travel_mm =
            self.drift_mm_per_s.abs() * (frames.max(1) - 1) as f64 / 2.0 / self.frame_rate_hz;
        if travel_mm > 1.0 {
            return Err(Error::invalid(
                "simulator parameter `drift_mm_per_s`",
                format!(
                    "moves the part {travel_mm:.2} mm from its pose during a sweep of \
                     {frames} frames; the first-order motion model holds to 1 mm"
                ),
            ));
        }
        Ok(())
    }

    /// Displacement of the part along `motion_direction_rig` at frame `k` of `n`,
    /// metres: the vibration (phase drawn from `seed`) plus the drift, zero-mean drift
    /// about mid-sweep.
    pub fn motion_m(&self, k: usize, n: usize) -> f64 {
        if self.vibration_mm == 0.0 && self.drift_mm_per_s == 0.0 {
            return 0.0;
        }
        let t_s = k as f64 / self.frame_rate_hz;
        let mid_s = (n.max(1) - 1) as f64 / 2.0 / self.frame_rate_hz;
        let phase = (crate::scene::hash64(self.seed ^ 0x0a1b_2c3d) >> 11) as f64
            / (1u64 << 53) as f64
            * std::f64::consts::TAU;
        let vib =
            self.vibration_mm * (std::f64::consts::TAU * self.vibration_hz * t_s + phase).sin();
        (vib + self.drift_mm_per_s * (t_s - mid_s)) * 1e-3
    }

    /// `motion_direction_rig` as a unit vector.
    pub fn motion_unit_rig(&self) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::from(self.motion_direction_rig).normalize()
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
