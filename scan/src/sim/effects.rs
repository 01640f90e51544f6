//! The named effects of a real scanner that the simulator can add to its default
//! physics, and the `field` preset that adds them all.
//!
//! Each effect is off in [`SimParams::default`]. Its *field value* is a magnitude
//! typical of the paper's rig in the field: a mobile multimedia projector, two
//! high-speed industrial cameras, and plaster, stone and ceramic objects scanned
//! away from a lab bench (`docs/simulator.md`, "Effects", gives the sources).

use super::SimParams;
use crate::{Error, Result};

/// An effect of a real scanner, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Effect {
    /// Light scattered under the surface: the line widens and shifts (`subsurface_mm`).
    Subsurface,
    /// One diffuse bounce of the line's light in concavities (`interreflection_rays`).
    Interreflection,
    /// Speckle of a partly coherent source (`speckle_contrast`).
    Speckle,
    /// Photo-response and dark-signal non-uniformity of the sensors (`prnu_fraction`,
    /// with `dsnu_dn` at its field value).
    FixedPattern,
    /// The sensors' pedestal (`black_level_dn`).
    BlackLevel,
    /// Vibration of the part during the sweep (`vibration_mm`).
    Motion,
}

impl Effect {
    /// Every effect, in the order `docs/simulator.md` lists them.
    pub const ALL: [Effect; 6] = [
        Effect::Subsurface,
        Effect::Interreflection,
        Effect::Speckle,
        Effect::FixedPattern,
        Effect::BlackLevel,
        Effect::Motion,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Effect::Subsurface => "subsurface",
            Effect::Interreflection => "interreflection",
            Effect::Speckle => "speckle",
            Effect::FixedPattern => "fixed-pattern",
            Effect::BlackLevel => "black-level",
            Effect::Motion => "motion",
        }
    }

    /// What the magnitude of [`Effect::apply`] is, with its unit.
    pub fn magnitude_unit(self) -> &'static str {
        match self {
            Effect::Subsurface => "mean free path, mm",
            Effect::Interreflection => "rays per pixel",
            Effect::Speckle => "contrast",
            Effect::FixedPattern => "PRNU, fraction RMS",
            Effect::BlackLevel => "DN",
            Effect::Motion => "vibration amplitude, mm",
        }
    }

    /// The magnitude of the `field` preset.
    pub fn field_magnitude(self) -> f64 {
        match self {
            Effect::Subsurface => 0.5,
            Effect::Interreflection => 16.0,
            Effect::Speckle => 0.1,
            Effect::FixedPattern => 0.01,
            Effect::BlackLevel => 4.0,
            Effect::Motion => 0.05,
        }
    }

    /// Turns the effect on in `params` at `magnitude` (its field value when `None`).
    ///
    /// ```
    /// use scan::sim::{Effect, SimParams};
    /// let mut p = SimParams::default();
    /// Effect::Subsurface.apply(&mut p, Some(0.5));
    /// Effect::Motion.apply(&mut p, None);
    /// assert_eq!((p.subsurface_mm, p.vibration_mm), (0.5, 0.05));
    /// ```
    pub fn apply(self, params: &mut SimParams, magnitude: Option<f64>) {
        let m = magnitude.unwrap_or(self.field_magnitude());
        match self {
            Effect::Subsurface => params.subsurface_mm = m,
            Effect::Interreflection => params.interreflection_rays = m.round().max(0.0) as u32,
            Effect::Speckle => params.speckle_contrast = m,
            Effect::FixedPattern => {
                params.prnu_fraction = m;
                params.dsnu_dn = FIELD_DSNU_DN;
            }
            Effect::BlackLevel => params.black_level_dn = m,
            Effect::Motion => params.vibration_mm = m,
        }
    }

    /// Parses `NAME` or `NAME=MAGNITUDE`; the error lists the names.
    ///
    /// ```
    /// use scan::sim::Effect;
    /// assert_eq!(Effect::parse("speckle=0.2").unwrap(), (Effect::Speckle, Some(0.2)));
    /// assert_eq!(Effect::parse("black-level").unwrap(), (Effect::BlackLevel, None));
    /// assert!(Effect::parse("glare").is_err());
    /// assert!(Effect::parse("speckle=x").is_err());
    /// ```
    pub fn parse(text: &str) -> Result<(Effect, Option<f64>)> {
        let (name, value) = match text.split_once('=') {
            Some((n, v)) => (n.trim(), Some(v.trim())),
            None => (text.trim(), None),
        };
        let Some(effect) = Effect::ALL.into_iter().find(|e| e.name() == name) else {
            let names: Vec<&str> = Effect::ALL.iter().map(|e| e.name()).collect();
            return Err(Error::invalid(
                "effect",
                format!("unknown effect `{name}`; known: {}", names.join(", ")),
            ));
        };
        let magnitude = match value {
            None => None,
            Some(v) => match v.parse::<f64>() {
                Ok(m) if m.is_finite() && m >= 0.0 => Some(m),
                _ => {
                    return Err(Error::invalid(
                        format!("effect `{name}`"),
                        format!(
                            "magnitude must be a number ≥ 0 ({}), got `{v}`",
                            effect.magnitude_unit()
                        ),
                    ))
                }
            },
        };
        Ok((effect, magnitude))
    }
}

/// Dark-signal non-uniformity of [`Effect::FixedPattern`], DN RMS.
pub const FIELD_DSNU_DN: f64 = 1.0;

impl SimParams {
    /// The `field` preset: the default physics with every [`Effect`] at its field
    /// value.
    pub fn field() -> SimParams {
        let mut p = SimParams::default();
        for e in Effect::ALL {
            e.apply(&mut p, None);
        }
        p
    }

    /// The effects that are on, in words with their magnitudes, or "no effects".
    ///
    /// ```
    /// use scan::sim::SimParams;
    /// assert_eq!(SimParams::default().effects_summary(), "no effects");
    /// let p = SimParams { black_level_dn: 4.0, vibration_mm: 0.05, ..SimParams::default() };
    /// assert_eq!(p.effects_summary(), "black level 4 DN, vibration 0.05 mm at 12 Hz");
    /// ```
    pub fn effects_summary(&self) -> String {
        let mut on = Vec::new();
        if self.subsurface_mm > 0.0 {
            on.push(format!(
                "subsurface {} mm ({} % single)",
                self.subsurface_mm,
                self.subsurface_single_fraction * 100.0
            ));
        }
        if self.interreflection_rays > 0 {
            on.push(format!(
                "interreflection {} rays",
                self.interreflection_rays
            ));
        }
        if self.speckle_contrast > 0.0 {
            on.push(format!(
                "speckle {} over {} px",
                self.speckle_contrast, self.speckle_decorrelation_proj_px
            ));
        }
        if self.prnu_fraction > 0.0 || self.dsnu_dn > 0.0 {
            on.push(format!(
                "PRNU {} % and DSNU {} DN",
                self.prnu_fraction * 100.0,
                self.dsnu_dn
            ));
        }
        if self.black_level_dn > 0.0 {
            on.push(format!("black level {} DN", self.black_level_dn));
        }
        if self.vibration_mm > 0.0 {
            on.push(format!(
                "vibration {} mm at {} Hz",
                self.vibration_mm, self.vibration_hz
            ));
        }
        if self.drift_mm_per_s != 0.0 {
            on.push(format!("drift {} mm/s", self.drift_mm_per_s));
        }
        if on.is_empty() {
            "no effects".to_string()
        } else {
            on.join(", ")
        }
    }

    /// The named preset `default` or `field`.
    pub fn preset(name: &str) -> Result<SimParams> {
        match name {
            "default" => Ok(SimParams::default()),
            "field" => Ok(SimParams::field()),
            other => Err(Error::invalid(
                "physics preset",
                format!("unknown preset `{other}`; known: default, field"),
            )),
        }
    }
}
