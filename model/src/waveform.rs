//! Time signals for references α_d(t) and open-loop torques, with the first
//! two derivatives the control law needs (α̇_d, α̈_d).

use crate::config::{finite, positive, ConfigError};
use serde::{Deserialize, Serialize};

/// A scalar signal of time; its unit is the unit of what it drives (rad for
/// a reference, N·m for a torque).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Waveform {
    /// value.
    Constant { value: f64 },
    /// offset + amplitude · sin(freq_rad_s · t + phase_rad).
    Sine {
        amplitude: f64,
        freq_rad_s: f64,
        #[serde(default)]
        phase_rad: f64,
        #[serde(default)]
        offset: f64,
    },
    /// before for t < at_s, after from then on (derivatives zero: the jump is
    /// a step in the error, not an impulse in α̈_d).
    Step { before: f64, after: f64, at_s: f64 },
}

/// Value and first two time derivatives of a signal.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WaveSample {
    pub value: f64,
    pub d1: f64,
    pub d2: f64,
}

impl Waveform {
    pub fn sample(&self, t_s: f64) -> WaveSample {
        match *self {
            Waveform::Constant { value } => WaveSample { value, d1: 0.0, d2: 0.0 },
            Waveform::Sine { amplitude, freq_rad_s, phase_rad, offset } => {
                let (s, c) = (freq_rad_s * t_s + phase_rad).sin_cos();
                WaveSample {
                    value: offset + amplitude * s,
                    d1: amplitude * freq_rad_s * c,
                    d2: -amplitude * freq_rad_s * freq_rad_s * s,
                }
            }
            Waveform::Step { before, after, at_s } => {
                WaveSample { value: if t_s < at_s { before } else { after }, d1: 0.0, d2: 0.0 }
            }
        }
    }

    pub fn validate(&self, origin: &str, key: &str) -> Result<(), ConfigError> {
        let k = |f: &str| format!("{key}.{f}");
        match *self {
            Waveform::Constant { value } => finite(origin, &k("value"), value),
            Waveform::Sine { amplitude, freq_rad_s, phase_rad, offset } => {
                finite(origin, &k("amplitude"), amplitude)?;
                positive(origin, &k("freq_rad_s"), freq_rad_s)?;
                finite(origin, &k("phase_rad"), phase_rad)?;
                finite(origin, &k("offset"), offset)
            }
            Waveform::Step { before, after, at_s } => {
                finite(origin, &k("before"), before)?;
                finite(origin, &k("after"), after)?;
                finite(origin, &k("at_s"), at_s)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_derivatives_match_finite_differences() {
        let w = Waveform::Sine { amplitude: 0.05, freq_rad_s: 0.1, phase_rad: 0.3, offset: 0.01 };
        let h = 1e-4;
        for t in [0.0, 1.0, 7.5, 31.0] {
            let (a, b, c) = (w.sample(t - h), w.sample(t), w.sample(t + h));
            assert!(((c.value - a.value) / (2.0 * h) - b.d1).abs() < 1e-9);
            assert!(((c.d1 - a.d1) / (2.0 * h) - b.d2).abs() < 1e-9);
        }
    }

    #[test]
    fn unknown_waveform_key_is_rejected() {
        #[derive(Debug, Deserialize)]
        #[allow(dead_code)]
        struct T {
            w: Waveform,
        }
        let err = crate::config::parse_toml::<T>("w = { kind = \"sine\", amplitude = 1, freq = 2 }", "t").unwrap_err();
        assert!(err.reason.contains("freq"), "{err}");
    }
}
