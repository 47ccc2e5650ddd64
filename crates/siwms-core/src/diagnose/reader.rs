//! # Reader of a measurement case (`docs/diagnosis.md` §Reader, `data_format.md`)
//!
//! Parses `case.toml`, the run CSVs and the optional road files from text (the CLI does the
//! file I/O and hands the contents over through a lookup closure). Every problem becomes an
//! [`Issue`] naming the file, the line and the column; a run with an error is refused (listed
//! with its reasons) and the others are diagnosed.

use serde::Deserialize;
use toml::Spanned;

use crate::params::Config;
use crate::road::{Burckhardt, IsoClass, Surface};

/// How bad an issue is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// The run (or the case, for case.toml errors) cannot be trusted and is refused.
    Error,
    /// Reported; the data are used (e.g. a gap in time).
    Warning,
    /// Informational (e.g. an extra column that is ignored).
    Notice,
}

/// One problem found in the input, with its location.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Issue {
    /// Stable code of the catalogue (`docs/diagnosis.md`), e.g. `E_NOT_NUMERIC`.
    pub code: &'static str,
    /// Severity.
    pub severity: Severity,
    /// File name relative to the case folder.
    pub file: String,
    /// 1-based line (0: the whole file).
    pub line: usize,
    /// 1-based character column (0: the whole line).
    pub column: usize,
    /// What is wrong and what to do.
    pub message: String,
}

impl core::fmt::Display for Issue {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let sev = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
            Severity::Notice => "notice",
        };
        write!(
            f,
            "{}:{}:{}: {sev} [{}] {}",
            self.file, self.line, self.column, self.code, self.message
        )
    }
}

/// The manoeuvre of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Manoeuvre {
    /// ABS braking (the command is recorded as `T_brake_cmd`).
    AbsBraking,
    /// Constant speed (a drive torque holds the speed; no brake).
    ConstantSpeed,
    /// Coast-down (neither drive nor brake).
    CoastDown,
}

impl Manoeuvre {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "abs_braking" => Self::AbsBraking,
            "constant_speed" => Self::ConstantSpeed,
            "coast_down" => Self::CoastDown,
            _ => return None,
        })
    }
}

/// The road of a run.
#[derive(Debug, Clone, PartialEq)]
pub enum RunRoad {
    /// Flat road.
    Flat,
    /// ISO 8608 class; with a seed the profile is reproducible, without one only its
    /// statistics are known (vertical channels are then compared in PSD only).
    Iso {
        /// Class.
        class: IsoClass,
        /// Generator seed, if the case gives one (an extension of the format).
        seed: Option<u64>,
    },
    /// Measured profile: x (m, 0 at the contact point at t = 0) and z (m).
    Measured {
        /// File name.
        file: String,
        /// ISO class the run declared besides its `road_z` column (None for a road file).
        declared_class: Option<IsoClass>,
        /// Distances.
        x: Vec<f64>,
        /// Elevations.
        z: Vec<f64>,
    },
}

/// Declared sensor properties of one channel.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct SensorSpec {
    /// RMS of the white measurement noise, channel units.
    pub noise_rms: Option<f64>,
    /// First-order bandwidth, Hz.
    pub bandwidth_hz: Option<f64>,
    /// Teeth of the wheel-speed tone ring.
    pub teeth: Option<u32>,
}

/// The channels a run CSV may carry, in contract order.
pub const CHANNELS: [&str; 11] = [
    "t",
    "v_vehicle",
    "omega_wheel",
    "az_body",
    "ax_body",
    "T_brake_cmd",
    "T_motor",
    "Fz_tire",
    "z_susp",
    "az_axle",
    "road_z",
];

/// Number of required channels (the first ones of [`CHANNELS`]).
pub const N_REQUIRED: usize = 6;

/// Index of a channel in [`CHANNELS`].
pub fn channel_index(name: &str) -> Option<usize> {
    CHANNELS.iter().position(|c| *c == name)
}

/// One accepted run.
#[derive(Debug, Clone)]
pub struct RunData {
    /// Run id.
    pub id: String,
    /// CSV file name.
    pub file: String,
    /// Manoeuvre.
    pub manoeuvre: Manoeuvre,
    /// Initial speed, m/s.
    pub v0_mps: f64,
    /// Burckhardt friction of the surface.
    pub friction: Burckhardt,
    /// ABS target slip of the surface (documentation only: the ABS is not re-simulated).
    pub lambda_star: f64,
    /// Surface name (or "custom").
    pub surface: String,
    /// Road.
    pub road: RunRoad,
    /// Whether the motor carried current.
    pub motor_on: bool,
    /// Columns by [`CHANNELS`] index; `None` when absent. Equal lengths.
    pub columns: Vec<Option<Vec<f64>>>,
    /// Gaps in time: (t before, t after).
    pub gaps: Vec<(f64, f64)>,
    /// The road is the `road_z` column laid over the *body's* travel ∫v_vehicle dt
    /// ([`road_from_time`]); the replay looks it up at the body's position
    /// (`Plant::road_follows_body`), so the contact meets the elevation measured at each
    /// instant.
    pub road_in_time: bool,
    /// Offsets of the vertical state at t = 0 from the one the replay's pre-roll gives, as
    /// (position m, velocity m/s) pairs of four modes' coordinates: the body; the wheel (ring,
    /// rotor and stator together); the ring alone (on the sidewall); ring and rotor together
    /// against the stator (on the bearing). Zero as read; the diagnosis estimates them for a
    /// run whose road has no history behind x = 0 (`diagnose::settle_initial_states`).
    pub body_ic: [f64; 8],
}

impl RunData {
    /// The column `name`, if present.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        channel_index(name).and_then(|i| self.columns[i].as_deref())
    }

    /// Time column.
    pub fn t(&self) -> &[f64] {
        self.columns[0].as_deref().expect("t is required")
    }

    /// Median spacing (m) of a road file's points; None for any other road.
    pub fn road_spacing_m(&self) -> Option<f64> {
        match &self.road {
            RunRoad::Measured { x, .. } if !self.road_in_time && x.len() >= 3 => {
                let mut dx: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
                dx.sort_by(f64::total_cmp);
                Some(dx[dx.len() / 2])
            }
            _ => None,
        }
    }

    /// Highest |v_vehicle| of the run, m/s.
    pub fn v_max(&self) -> f64 {
        self.col("v_vehicle")
            .map_or(0.0, |v| v.iter().fold(0.0f64, |m, x| m.max(x.abs())))
    }

    /// The band (Hz) a coarse road file resolves: when the road's spatial Nyquist frequency
    /// at the run's highest speed, f_n = v_max / (2 Δx) with Δx the median spacing of the
    /// file, is below 90 % of the sampling Nyquist frequency, [`ROAD_BAND_FRACTION`] · f_n.
    /// Between its points the profile is unknown (the replay interpolates linearly, and its
    /// kinks are a road the tyre may never have met; at half the speed the same wavelengths
    /// sit at half the frequency), so the vertical channels are compared only below this band.
    /// None for a road file that resolves the sampled band (1 cm at 10 m/s and 1 kHz), and for
    /// any other road (`road_z` is sampled with the run).
    pub fn road_band_hz(&self) -> Option<f64> {
        let f_n = self.v_max() / (2.0 * self.road_spacing_m()?);
        (f_n > 0.0 && f_n < 0.9 * 0.5 / super::median_dt(self.t()))
            .then_some(ROAD_BAND_FRACTION * f_n)
    }
}

/// Fraction of a road file's spatial Nyquist frequency (at the highest speed) up to which the
/// vertical channels are compared ([`RunData::road_band_hz`]). On the seed-2034 null case c000
/// with its 5 mm road files thinned to 5 cm, every channel compared at full band made az_axle
/// 11× its signal in the bearing band, and three effect cases had a road enveloping or a
/// bearing clearance named second.
pub const ROAD_BAND_FRACTION: f64 = 0.5;

/// A refused run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RefusedRun {
    /// Run id (or the file name when the id is unknown).
    pub id: String,
    /// The errors that made it untrustworthy.
    pub reasons: Vec<String>,
}

/// A parsed case.
#[derive(Debug, Clone)]
pub struct Case {
    /// Free-text name.
    pub name: String,
    /// Nominal configuration with the `[vehicle]` overrides applied.
    pub config: Config,
    /// Declared sensors, by channel name.
    pub sensors: Vec<(String, SensorSpec)>,
    /// Nominal sample rate, Hz.
    pub sample_rate_hz: Option<f64>,
    /// Accepted runs.
    pub runs: Vec<RunData>,
    /// Refused runs.
    pub refused: Vec<RefusedRun>,
    /// Every issue found, in reading order.
    pub issues: Vec<Issue>,
}

impl Case {
    /// Declared sensor of a channel.
    pub fn sensor(&self, channel: &str) -> SensorSpec {
        self.sensors
            .iter()
            .find(|(c, _)| c == channel)
            .map(|(_, s)| *s)
            .unwrap_or_default()
    }
}

#[derive(Deserialize)]
struct RawCase {
    format: Option<Spanned<String>>,
    name: Option<String>,
    vehicle: Option<toml::Table>,
    sensors: Option<toml::Table>,
    #[serde(default)]
    run: Vec<RawRun>,
}

#[derive(Deserialize)]
struct RawRun {
    id: Option<Spanned<String>>,
    file: Option<Spanned<String>>,
    manoeuvre: Option<Spanned<String>>,
    v0_mps: Option<Spanned<f64>>,
    surface: Option<Spanned<String>>,
    friction: Option<Spanned<toml::Table>>,
    road: Option<Spanned<toml::Table>>,
    motor_on: Option<bool>,
}

/// 1-based (line, column) of byte offset `pos` in `text`.
pub fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(text.len());
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

const CASE_FILE: &str = "case.toml";

fn issue(
    code: &'static str,
    severity: Severity,
    file: &str,
    (line, column): (usize, usize),
    message: String,
) -> Issue {
    Issue {
        code,
        severity,
        file: file.to_string(),
        line,
        column,
        message,
    }
}

/// `text` without a leading UTF-8 byte-order mark (written by spreadsheet programs and
/// `utf-8-sig` encoders; it is not part of the first header name).
fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// Reads a case: `case_toml` is the text of case.toml, `load` returns the text of another file
/// of the case folder by name (None when it does not exist). `Err` carries the issues when
/// case.toml itself cannot be trusted (the whole case is refused).
pub fn read_case(
    case_toml: &str,
    load: &mut dyn FnMut(&str) -> Option<String>,
) -> Result<Case, Vec<Issue>> {
    let case_toml = strip_bom(case_toml);
    let at = |sp: core::ops::Range<usize>| line_col(case_toml, sp.start);
    let raw: RawCase = toml::from_str(case_toml).map_err(|e| {
        let lc = e.span().map(at).unwrap_or((0, 0));
        vec![issue(
            "E_CASE_SYNTAX",
            Severity::Error,
            CASE_FILE,
            lc,
            format!("case.toml is not valid: {}", e.message()),
        )]
    })?;
    let mut fatal = Vec::new();
    match &raw.format {
        Some(f) if f.get_ref() == "siwms-measurement/1" => {}
        Some(f) => fatal.push(issue(
            "E_FORMAT",
            Severity::Error,
            CASE_FILE,
            at(f.span()),
            format!(
                "format = \"{}\" is not supported: this reader knows \"siwms-measurement/1\"",
                f.get_ref()
            ),
        )),
        None => fatal.push(issue(
            "E_FORMAT",
            Severity::Error,
            CASE_FILE,
            (1, 1),
            "the `format` key is missing: write format = \"siwms-measurement/1\"".into(),
        )),
    }
    let mut config = Config::default();
    if let Some(v) = &raw.vehicle {
        for (k, val) in v {
            let text = match val {
                toml::Value::Float(x) => x.to_string(),
                toml::Value::Integer(i) => i.to_string(),
                other => other.to_string(),
            };
            let ok = config.set(&format!("vehicle.{k}"), &text).is_ok()
                || config.set(&format!("tire.{k}"), &text).is_ok();
            if !ok {
                let pos = case_toml
                    .find(&format!("{k} "))
                    .or_else(|| case_toml.find(k));
                fatal.push(issue(
                    "E_UNKNOWN_PARAM",
                    Severity::Error,
                    CASE_FILE,
                    pos.map_or((0, 0), |p| line_col(case_toml, p)),
                    format!("[vehicle] {k} = {text} is not a valid vehicle or tire parameter (see `siwms-cli params`)"),
                ));
            }
        }
    }
    if let Err(e) = config.validate() {
        fatal.push(issue(
            "E_UNKNOWN_PARAM",
            Severity::Error,
            CASE_FILE,
            (0, 0),
            format!("the [vehicle] overrides give an invalid model: {e}"),
        ));
    }
    let mut sensors = Vec::new();
    let mut sample_rate_hz = None;
    if let Some(s) = &raw.sensors {
        for (k, val) in s {
            if k == "sample_rate_hz" {
                sample_rate_hz = val.as_float().or(val.as_integer().map(|i| i as f64));
                continue;
            }
            let mut spec = SensorSpec::default();
            if let Some(t) = val.as_table() {
                let num = |key: &str| {
                    t.get(key)
                        .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
                };
                spec.noise_rms = num("noise_rms");
                spec.bandwidth_hz = num("bandwidth_hz");
                spec.teeth = num("teeth").map(|x| x as u32);
            }
            sensors.push((k.clone(), spec));
        }
    }
    if !fatal.is_empty() {
        return Err(fatal);
    }

    let mut issues = Vec::new();
    let mut runs = Vec::new();
    let mut refused = Vec::new();
    if raw.run.is_empty() {
        issues.push(issue(
            "E_NO_RUNS",
            Severity::Error,
            CASE_FILE,
            (0, 0),
            "the case lists no [[run]]".into(),
        ));
    }
    let mut seen_ids: Vec<String> = Vec::new();
    for (k, r) in raw.run.iter().enumerate() {
        let mut errs: Vec<Issue> = Vec::new();
        let id =
            r.id.as_ref()
                .map(|s| s.get_ref().clone())
                .unwrap_or_else(|| format!("run#{}", k + 1));
        let mut need = |name: &str| {
            errs.push(issue(
                "E_RUN_KEY_MISSING",
                Severity::Error,
                CASE_FILE,
                (0, 0),
                format!("[[run]] {id}: the key `{name}` is required"),
            ))
        };
        if r.id.is_none() {
            need("id");
        }
        if r.file.is_none() {
            need("file");
        }
        if r.v0_mps.is_none() {
            need("v0_mps");
        }
        if r.manoeuvre.is_none() {
            need("manoeuvre");
        }
        if let Some(sid) = &r.id {
            if seen_ids.contains(sid.get_ref()) {
                errs.push(issue(
                    "E_DUPLICATE_RUN_ID",
                    Severity::Error,
                    CASE_FILE,
                    at(sid.span()),
                    format!("run id `{id}` is used twice"),
                ));
            }
            seen_ids.push(sid.get_ref().clone());
        }
        let manoeuvre = r.manoeuvre.as_ref().and_then(|m| {
            let v = Manoeuvre::parse(m.get_ref());
            if v.is_none() {
                errs.push(issue(
                    "E_UNKNOWN_MANOEUVRE",
                    Severity::Error,
                    CASE_FILE,
                    at(m.span()),
                    format!(
                        "manoeuvre `{}` is not one of abs_braking, constant_speed, coast_down",
                        m.get_ref()
                    ),
                ));
            }
            v
        });
        // Friction: a Table 1 surface, or [run.friction] c1, c2, c3.
        let mut surface_name = "dry_asphalt".to_string();
        let mut friction = Surface::DryAsphalt.burckhardt();
        let mut lambda_star = Surface::DryAsphalt.lambda_star_table();
        if let Some(fr) = &r.friction {
            let g = |key: &str| {
                fr.get_ref()
                    .get(key)
                    .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
            };
            match (g("c1"), g("c2"), g("c3")) {
                (Some(c1), Some(c2), Some(c3)) if c1 > 0.0 && c2 > 0.0 && c3 >= 0.0 => {
                    friction = Burckhardt::new(c1, c2, c3);
                    lambda_star = friction.lambda_star().unwrap_or(0.1);
                    surface_name = "custom".into();
                }
                _ => errs.push(issue(
                    "E_BAD_FRICTION",
                    Severity::Error,
                    CASE_FILE,
                    at(fr.span()),
                    "[run.friction] needs c1 > 0, c2 > 0, c3 >= 0".into(),
                )),
            }
        } else if let Some(s) = &r.surface {
            match Surface::ALL.iter().find(|x| x.name() == s.get_ref()) {
                Some(x) => {
                    friction = x.burckhardt();
                    lambda_star = x.lambda_star_table();
                    surface_name = x.name().into();
                }
                None => errs.push(issue(
                    "E_UNKNOWN_SURFACE",
                    Severity::Error,
                    CASE_FILE,
                    at(s.span()),
                    format!(
                        "surface `{}` is not a Table 1 name ({}); or give [run.friction] c1, c2, c3",
                        s.get_ref(),
                        Surface::ALL.map(|x| x.name()).join(", ")
                    ),
                )),
            }
        }
        // Road.
        let mut road = RunRoad::Flat;
        if let Some(rt) = &r.road {
            let t = rt.get_ref();
            if let Some(f) = t.get("file").and_then(|v| v.as_str()) {
                match load(f) {
                    None => errs.push(issue(
                        "E_ROAD_FILE_MISSING",
                        Severity::Error,
                        CASE_FILE,
                        at(rt.span()),
                        format!("road file `{f}` does not exist in the case folder"),
                    )),
                    Some(text) => match parse_road(&text, f) {
                        Ok((x, z)) => {
                            road = RunRoad::Measured {
                                file: f.to_string(),
                                declared_class: None,
                                x,
                                z,
                            }
                        }
                        Err(e) => errs.push(e),
                    },
                }
            } else if let Some(c) = t.get("iso_class").and_then(|v| v.as_str()) {
                match crate::params::RoadClass::parse(c) {
                    Some(crate::params::RoadClass::Iso(class)) => {
                        road = RunRoad::Iso {
                            class,
                            seed: t.get("seed").and_then(|v| v.as_integer()).map(|s| s as u64),
                        }
                    }
                    Some(crate::params::RoadClass::Flat) => road = RunRoad::Flat,
                    None => errs.push(issue(
                        "E_BAD_ROAD",
                        Severity::Error,
                        CASE_FILE,
                        at(rt.span()),
                        format!("iso_class `{c}` is not one of A..H"),
                    )),
                }
            } else {
                errs.push(issue(
                    "E_BAD_ROAD",
                    Severity::Error,
                    CASE_FILE,
                    at(rt.span()),
                    "road needs { iso_class = \"B\" } or { file = \"road_x.csv\" }".into(),
                ));
            }
        }
        // The run file.
        let mut columns = None;
        let mut gaps = Vec::new();
        if let Some(f) = &r.file {
            match load(f.get_ref()) {
                None => errs.push(issue(
                    "E_RUN_FILE_MISSING",
                    Severity::Error,
                    CASE_FILE,
                    at(f.span()),
                    format!(
                        "run file `{}` does not exist in the case folder",
                        f.get_ref()
                    ),
                )),
                Some(text) => {
                    let v0 = r.v0_mps.as_ref().map(|v| *v.get_ref());
                    let (cols, mut found, g) = parse_run_csv(&text, f.get_ref(), v0);
                    gaps = g;
                    for i in found.drain(..) {
                        if i.severity == Severity::Error {
                            errs.push(i);
                        } else {
                            issues.push(i);
                        }
                    }
                    columns = cols;
                }
            }
        }
        if errs.is_empty() {
            if let (Some(columns), Some(m), Some(v0), Some(file)) =
                (columns, manoeuvre, r.v0_mps.as_ref(), r.file.as_ref())
            {
                // A road measured in time under the contact point: the profile over the
                // travelled distance, unless the case gives a road file.
                let mut road_in_time = false;
                if !matches!(road, RunRoad::Measured { .. }) {
                    let ci = |n| channel_index(n).expect("known channel");
                    if let (Some(t), Some(v), Some(z)) = (
                        columns[0].as_deref(),
                        columns[ci("v_vehicle")].as_deref(),
                        columns[ci("road_z")].as_deref(),
                    ) {
                        if let Some((x, zs)) = road_from_time(t, v, z) {
                            issues.push(issue(
                                "N_ROAD_FROM_ROAD_Z",
                                Severity::Notice,
                                file.get_ref(),
                                (0, 0),
                                format!(
                                    "run `{id}`: the road profile is the `road_z` column over the \
                                     travelled distance ∫v_vehicle dt ({:.1} m, {} points), \
                                     met by the replay's contact at the time it was measured; \
                                     it replaces the declared road {}",
                                    x.last().copied().unwrap_or(0.0),
                                    x.len(),
                                    road_label(&road)
                                ),
                            ));
                            let declared_class = match &road {
                                RunRoad::Iso { class, .. } => Some(*class),
                                _ => None,
                            };
                            road = RunRoad::Measured {
                                file: format!("{}:road_z", file.get_ref()),
                                declared_class,
                                x,
                                z: zs,
                            };
                            road_in_time = true;
                        }
                    }
                }
                // A road file that ends before the run does: the samples after the contact
                // leaves the profile are not diagnosed (the model would hold its end value).
                let mut columns = columns;
                if let (RunRoad::Measured { x, file: rf, .. }, false) = (&road, road_in_time) {
                    let ci = |n| channel_index(n).expect("known channel");
                    let x_end = x.last().copied().unwrap_or(0.0);
                    let cut = match (columns[0].as_deref(), columns[ci("v_vehicle")].as_deref()) {
                        (Some(t), Some(v)) => {
                            let s = super::signal::cumulative_trapezoid(t, v);
                            s.iter()
                                .position(|si| *si > x_end - ROAD_END_MARGIN_M)
                                .map(|i| (i, t[i], s.last().copied().unwrap_or(0.0)))
                        }
                        _ => None,
                    };
                    if let Some((i_end, t_end, travel)) = cut {
                        let line = r.road.as_ref().map_or((0, 0), |x| at(x.span()));
                        if i_end < MIN_SAMPLES {
                            errs.push(issue(
                                "E_ROAD_TOO_SHORT_FOR_RUN",
                                Severity::Error,
                                CASE_FILE,
                                line,
                                format!(
                                    "run `{id}`: the road file `{rf}` ends at x = {x_end:.2} m, \
                                     and the run travels {travel:.2} m: fewer than {MIN_SAMPLES} \
                                     samples lie on the profile; give a profile that covers the run"
                                ),
                            ));
                        } else {
                            issues.push(issue(
                                "W_ROAD_SHORT",
                                Severity::Warning,
                                CASE_FILE,
                                line,
                                format!(
                                    "run `{id}`: the road file `{rf}` ends at x = {x_end:.2} m, \
                                     and the run travels {travel:.2} m: the samples from \
                                     t = {t_end:.3} s on (where the contact comes within \
                                     {ROAD_END_MARGIN_M} m of the profile's end) are not diagnosed; \
                                     give a profile that covers the run"
                                ),
                            ));
                            for c in columns.iter_mut().flatten() {
                                c.truncate(i_end);
                            }
                            gaps.retain(|g| g.1 < t_end);
                        }
                    }
                }
                if errs.is_empty() {
                    if let RunRoad::Iso { class, seed: None } = &road {
                        issues.push(issue(
                            "W_ROAD_CLASS_ONLY",
                            Severity::Warning,
                            CASE_FILE,
                            r.road.as_ref().map_or((0, 0), |x| at(x.span())),
                            format!(
                                "run `{id}`: the road is known only as ISO class {} (no road file, \
                                 no `road_z` column, no seed), and the road drives every channel \
                                 (the vertical ones directly, omega_wheel and ax_body through the \
                                 tyre load and the ABS): the run is read but not compared in time; \
                                 give the measured profile as `road = {{ file = \"road_<name>.csv\" }}` \
                                 or a `road_z` column",
                                class.name()
                            ),
                        ));
                    }
                    runs.push(RunData {
                        id,
                        file: file.get_ref().clone(),
                        manoeuvre: m,
                        v0_mps: *v0.get_ref(),
                        friction,
                        lambda_star,
                        surface: surface_name,
                        road,
                        motor_on: r.motor_on.unwrap_or(false),
                        columns,
                        gaps,
                        road_in_time,
                        body_ic: [0.0; 8],
                    });
                    let last = runs.last().expect("just pushed");
                    if let (Some(f), Some(dx)) = (last.road_band_hz(), last.road_spacing_m()) {
                        // The spacing that would resolve 90 % of the Nyquist band.
                        let fine = last.v_max() * super::median_dt(last.t()) / 0.9;
                        issues.push(issue(
                            "N_ROAD_COARSE",
                            Severity::Notice,
                            CASE_FILE,
                            r.road.as_ref().map_or((0, 0), |x| at(x.span())),
                            format!(
                                "run `{}`: the road file's points are {:.1} mm apart at up to \
                                 {:.1} m/s: its vertical channels are compared below {} Hz \
                                 only (a profile every {:.1} mm or closer is compared over the \
                                 whole band)",
                                last.id,
                                1e3 * dx,
                                last.v_max(),
                                three_digits(f),
                                1e3 * fine
                            ),
                        ));
                    }
                    continue;
                }
            }
        }
        refused.push(RefusedRun {
            id,
            reasons: errs.iter().map(|e| e.to_string()).collect(),
        });
        issues.extend(errs);
    }
    Ok(Case {
        name: raw.name.unwrap_or_default(),
        config,
        sensors,
        sample_rate_hz,
        runs,
        refused,
        issues,
    })
}

/// How a declared road reads in a notice.
fn road_label(r: &RunRoad) -> String {
    match r {
        RunRoad::Flat => "(flat)".into(),
        RunRoad::Iso { class, seed: None } => {
            format!("(ISO class {}, statistics only)", class.name())
        }
        RunRoad::Iso {
            class,
            seed: Some(s),
        } => format!("(ISO class {}, seed {s})", class.name()),
        RunRoad::Measured { file, .. } => format!("(file {file})"),
    }
}

/// Smallest spacing kept between the points of a road built from `road_z`, m (half the
/// model's default road grid of 5 mm; at walking pace the samples crowd closer).
pub const ROAD_Z_MIN_SPACING_M: f64 = 0.0025;

/// Distance (m) the body's travel keeps from the end of a road file: the tyre ring sits behind
/// the body (15 cm braking at 0.8 g on the hub compliance) and meets the road over a contact
/// patch of about ±10 cm around it, so a body within this distance of the end may already
/// have its contact on the held end value.
pub const ROAD_END_MARGIN_M: f64 = 0.25;

/// `x` (> 0) with three significant digits.
fn three_digits(x: f64) -> String {
    let d = (2.0 - x.log10().floor()).clamp(0.0, 12.0) as usize;
    format!("{x:.d$}")
}

/// Fewest samples a run needs to be diagnosed (`E_TOO_SHORT`).
pub const MIN_SAMPLES: usize = 50;

/// Spacing of travel (m) a `road_z` column is resampled to between its samples by
/// [`road_from_time`]: below the model's default road grid of 5 mm.
pub const ROAD_Z_RESAMPLE_SPACING_M: f64 = 0.004;

/// Most points [`road_from_time`] puts between two samples of a `road_z` column (with
/// [`ROAD_Z_RESAMPLE_SPACING_M`], a 4 mm grid up to 64 mm of travel per sample: 64 m/s at
/// 1 kHz).
pub const ROAD_Z_RESAMPLE_MAX: usize = 16;

/// The road profile (x, z) of a `road_z` column sampled in time, laid over the body's travel
/// x = ∫ v_vehicle dt from the first sample (trapezoid; the replay's own travel), thinned by
/// [`road_over_travel`]. None when fewer than 2 points remain.
///
/// Between samples the column is reconstructed in time by a natural cubic spline and resampled
/// every [`ROAD_Z_RESAMPLE_SPACING_M`] of travel (x linear in time between samples), because
/// the profile is then looked up by linear interpolation: a chord between 1 kHz samples at
/// 16 m/s (16 mm of road) loses 3–8 % of the road's amplitude at 100–155 Hz (1 − sinc² of the
/// sample interval), the tyre-belt band, which braking couples into az_axle (docs/diagnosis.md
/// §2). A column with a non-finite value or non-increasing time is laid out as sampled.
pub fn road_from_time(t: &[f64], v: &[f64], z: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    let x = super::signal::cumulative_trapezoid(t, v);
    let n = x.len().min(z.len());
    let Some(m) = super::signal::natural_spline(&t[..n], &z[..n]) else {
        return road_over_travel(&x, z);
    };
    let (mut xs, mut zs) = (Vec::with_capacity(2 * n), Vec::with_capacity(2 * n));
    for i in 0..n {
        xs.push(x[i]);
        zs.push(z[i]);
        if i + 1 == n {
            break;
        }
        let dx = x[i + 1] - x[i];
        let parts = (dx / ROAD_Z_RESAMPLE_SPACING_M)
            .ceil()
            .clamp(1.0, ROAD_Z_RESAMPLE_MAX as f64) as usize;
        for k in 1..parts {
            let u = k as f64 / parts as f64;
            xs.push(x[i] + u * dx);
            zs.push(super::signal::spline_at(&t[..n], &z[..n], &m, i, u));
        }
    }
    road_over_travel(&xs, &zs)
}

/// The road profile (x, z) of elevations `z` met at the travels `x` (m): one point per
/// [`ROAD_Z_MIN_SPACING_M`] of forward travel (the first sample of each step kept; standstill
/// and backward steps add none), so x is strictly increasing. None when fewer than 2 points
/// remain.
pub fn road_over_travel(x: &[f64], z: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = x.len().min(z.len());
    let (mut xs, mut zs) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for i in 0..n {
        let ahead = match xs.last() {
            Some(&l) => x[i] >= l + ROAD_Z_MIN_SPACING_M,
            None => true,
        };
        if ahead {
            xs.push(x[i]);
            zs.push(z[i]);
        }
    }
    (xs.len() >= 2).then_some((xs, zs))
}

/// Parses a road file `x,z` (x strictly increasing).
pub fn parse_road(text: &str, file: &str) -> Result<(Vec<f64>, Vec<f64>), Issue> {
    let text = strip_bom(text);
    let mut x = Vec::new();
    let mut z = Vec::new();
    let mut header = true;
    for (ln, line) in text.lines().enumerate() {
        let line_no = ln + 1;
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        if header {
            header = false;
            let h: Vec<&str> = l.split(',').map(str::trim).collect();
            if h != ["x", "z"] {
                return Err(issue(
                    "E_ROAD_HEADER",
                    Severity::Error,
                    file,
                    (line_no, 1),
                    format!("road file header must be `x,z`, got `{l}`"),
                ));
            }
            continue;
        }
        let mut vals = [0.0; 2];
        let mut col = 1;
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != 2 {
            return Err(issue(
                "E_FIELD_COUNT",
                Severity::Error,
                file,
                (line_no, 1),
                format!("expected 2 fields, found {}", fields.len()),
            ));
        }
        for (k, f) in fields.iter().enumerate() {
            match f.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => vals[k] = v,
                _ => {
                    return Err(issue(
                        "E_NOT_NUMERIC",
                        Severity::Error,
                        file,
                        (line_no, col),
                        format!("`{}` is not a finite number", f.trim()),
                    ))
                }
            }
            col += f.chars().count() + 1;
        }
        if let Some(&last) = x.last() {
            if vals[0] <= last {
                return Err(issue(
                    "E_ROAD_NOT_INCREASING",
                    Severity::Error,
                    file,
                    (line_no, 1),
                    format!(
                        "x = {} does not increase (previous x = {last}): x must be strictly increasing",
                        vals[0]
                    ),
                ));
            }
        }
        x.push(vals[0]);
        z.push(vals[1]);
    }
    if x.len() < 2 {
        return Err(issue(
            "E_ROAD_TOO_SHORT",
            Severity::Error,
            file,
            (0, 0),
            "a road file needs at least 2 points".into(),
        ));
    }
    Ok((x, z))
}

/// Largest plausible |acceleration| of a body or axle accelerometer, m/s².
pub const ACCEL_LIMIT: f64 = 200.0;

type Parsed = (Option<Vec<Option<Vec<f64>>>>, Vec<Issue>, Vec<(f64, f64)>);

/// Parses a run CSV; returns the columns (None when unusable), the issues and the gaps.
pub fn parse_run_csv(text: &str, file: &str, v0_mps: Option<f64>) -> Parsed {
    let text = strip_bom(text);
    let mut issues = Vec::new();
    let err = |code, lc, m: String| issue(code, Severity::Error, file, lc, m);
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((hl, header)) = lines.next() else {
        issues.push(err("E_EMPTY_FILE", (1, 1), "the file is empty".into()));
        return (None, issues, vec![]);
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut map: Vec<Option<usize>> = vec![None; names.len()];
    let mut present = [false; CHANNELS.len()];
    let mut col = 1;
    for (k, n) in names.iter().enumerate() {
        match channel_index(n) {
            Some(ci) if present[ci] => issues.push(err(
                "E_DUPLICATE_COLUMN",
                (hl + 1, col),
                format!("column `{n}` appears twice"),
            )),
            Some(ci) => {
                present[ci] = true;
                map[k] = Some(ci);
            }
            None => issues.push(issue(
                "N_EXTRA_COLUMN",
                Severity::Notice,
                file,
                (hl + 1, col),
                format!("column `{n}` is not part of the format and is ignored"),
            )),
        }
        col += header.split(',').nth(k).map_or(0, |s| s.chars().count()) + 1;
    }
    for (ci, name) in CHANNELS.iter().enumerate().take(N_REQUIRED) {
        if !present[ci] {
            issues.push(err(
                "E_MISSING_COLUMN",
                (hl + 1, 1),
                format!("the required column `{name}` is missing from the header"),
            ));
        }
    }
    if issues.iter().any(|i| i.severity == Severity::Error) {
        return (None, issues, vec![]);
    }
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); CHANNELS.len()];
    let mut line_of: Vec<usize> = Vec::new();
    let mut missing_fill = 0usize;
    let mut n_errors = 0usize;
    for (ln, line) in lines {
        let line_no = ln + 1;
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != names.len() {
            issues.push(err(
                "E_FIELD_COUNT",
                (line_no, 1),
                format!("{} fields, the header has {}", fields.len(), names.len()),
            ));
            n_errors += 1;
            if n_errors > 20 {
                break;
            }
            continue;
        }
        let mut row = [f64::NAN; CHANNELS.len()];
        let mut col = 1;
        let mut bad = false;
        for (k, f) in fields.iter().enumerate() {
            if let Some(ci) = map[k] {
                let s = f.trim();
                if s.is_empty() {
                    if ci == 0 {
                        issues.push(err(
                            "E_MISSING_TIME",
                            (line_no, col),
                            "the time field is empty".into(),
                        ));
                        bad = true;
                    } else {
                        missing_fill += 1;
                    }
                } else {
                    match s.parse::<f64>() {
                        Ok(v) if v.is_finite() => row[ci] = v,
                        Ok(v) => {
                            issues.push(err(
                                "E_NOT_FINITE",
                                (line_no, col),
                                format!("`{}` = {v} is not a finite number", names[k]),
                            ));
                            bad = true;
                        }
                        Err(_) => {
                            issues.push(err(
                                "E_NOT_NUMERIC",
                                (line_no, col),
                                format!("`{s}` in column `{}` is not a number", names[k]),
                            ));
                            bad = true;
                        }
                    }
                }
            }
            col += f.chars().count() + 1;
        }
        if bad {
            n_errors += 1;
            if n_errors > 20 {
                break;
            }
            continue;
        }
        for (ci, c) in cols.iter_mut().enumerate() {
            if present[ci] {
                c.push(row[ci]);
            }
        }
        line_of.push(line_no);
    }
    if n_errors > 0 {
        return (None, issues, vec![]);
    }
    let n = cols[0].len();
    if n == 0 {
        issues.push(err(
            "E_NO_DATA",
            (hl + 1, 1),
            "the file has a header but no data rows".into(),
        ));
        return (None, issues, vec![]);
    }
    if n < MIN_SAMPLES {
        issues.push(err(
            "E_TOO_SHORT",
            (0, 0),
            format!("{n} samples: at least {MIN_SAMPLES} are needed to diagnose a run"),
        ));
        return (None, issues, vec![]);
    }
    // Time: strictly increasing; gaps reported.
    let t = &cols[0];
    let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    for (k, dt) in dts.iter().enumerate() {
        if *dt < 0.0 {
            issues.push(err(
                "E_TIME_BACKWARDS",
                (line_of[k + 1], 1),
                format!("t = {} goes back from t = {}", t[k + 1], t[k]),
            ));
            break;
        }
        if *dt == 0.0 {
            issues.push(err(
                "E_TIME_DUPLICATE",
                (line_of[k + 1], 1),
                format!("t = {} is repeated", t[k]),
            ));
            break;
        }
    }
    let mut gaps = Vec::new();
    if !issues.iter().any(|i| i.severity == Severity::Error) {
        dts.sort_by(f64::total_cmp);
        let med = dts[dts.len() / 2];
        for k in 0..n - 1 {
            if t[k + 1] - t[k] > 2.5 * med {
                gaps.push((t[k], t[k + 1]));
                issues.push(issue(
                    "W_GAP",
                    Severity::Warning,
                    file,
                    (line_of[k + 1], 1),
                    format!(
                        "gap in time from t = {} to {} s ({} samples missing at the median period {med:.3e} s): not interpolated; replay windows stop at it",
                        t[k],
                        t[k + 1],
                        ((t[k + 1] - t[k]) / med).round() as i64 - 1
                    ),
                ));
            }
        }
    }
    // Empty fields: filled by linear interpolation between neighbours, with a warning.
    if missing_fill > 0 {
        issues.push(issue(
            "W_MISSING_VALUES",
            Severity::Warning,
            file,
            (0, 0),
            format!("{missing_fill} empty fields filled by linear interpolation between their neighbours"),
        ));
        for (ci, c) in cols.iter_mut().enumerate().skip(1) {
            if present[ci] && !fill_missing(c) {
                if ci < N_REQUIRED {
                    issues.push(err(
                        "E_COLUMN_EMPTY",
                        (hl + 1, 1),
                        format!("the required column `{}` has no value at all", CHANNELS[ci]),
                    ));
                } else {
                    // An optional channel that was not recorded: as if it were absent.
                    present[ci] = false;
                    issues.push(issue(
                        "W_COLUMN_EMPTY",
                        Severity::Warning,
                        file,
                        (hl + 1, 1),
                        format!(
                            "optional column `{}` has no value at all and is treated as absent",
                            CHANNELS[ci]
                        ),
                    ));
                }
            }
        }
    }
    // Units that cannot be right.
    for name in ["az_body", "ax_body", "az_axle"] {
        let ci = channel_index(name).expect("known channel");
        if present[ci] {
            if let Some(k) = cols[ci].iter().position(|v| v.abs() > ACCEL_LIMIT) {
                let col = names.iter().position(|n| *n == name).unwrap_or(0) + 1;
                issues.push(err(
                    "E_UNIT_ACCEL",
                    (line_of[k], col),
                    format!(
                        "|{name}| = {} m/s² exceeds {ACCEL_LIMIT} m/s²: wrong unit (mm/s², or g not removed?) or a broken sensor",
                        cols[ci][k]
                    ),
                ));
            }
        }
    }
    if let Some(v0) = v0_mps {
        let v = cols[1][0];
        let col = names.iter().position(|n| *n == "v_vehicle").unwrap_or(0) + 1;
        if v0 > 0.5 && (v / (v0 * 3.6) - 1.0).abs() < 0.1 {
            issues.push(err(
                "E_UNIT_SPEED_KMH",
                (line_of[0], col),
                format!("v_vehicle = {v} at the first sample with v0_mps = {v0}: the speed is in km/h, not m/s"),
            ));
        } else if (v - v0).abs() > 0.15 * v0 + 0.5 {
            issues.push(err(
                "E_V0_MISMATCH",
                (line_of[0], col),
                format!("v_vehicle = {v} m/s at the first sample does not match v0_mps = {v0}"),
            ));
        }
        let w = cols[2][0];
        let wc = names.iter().position(|n| *n == "omega_wheel").unwrap_or(0) + 1;
        let w_expected = v0 / 0.31;
        if v0 > 0.5 && (w / (w_expected * 60.0 / core::f64::consts::TAU) - 1.0).abs() < 0.1 {
            issues.push(err(
                "E_UNIT_OMEGA_RPM",
                (line_of[0], wc),
                format!("omega_wheel = {w} at the first sample: expected ≈ {w_expected:.1} rad/s; the wheel speed is in rpm"),
            ));
        }
    }
    let out: Vec<Option<Vec<f64>>> = cols
        .into_iter()
        .enumerate()
        .map(|(ci, c)| present[ci].then_some(c))
        .collect();
    let ok = !issues.iter().any(|i| i.severity == Severity::Error);
    (ok.then_some(out), issues, gaps)
}

/// Linear interpolation over NaN entries; false if all are NaN.
fn fill_missing(c: &mut [f64]) -> bool {
    let known: Vec<usize> = (0..c.len()).filter(|&i| c[i].is_finite()).collect();
    if known.is_empty() {
        return false;
    }
    for i in 0..c.len() {
        if c[i].is_finite() {
            continue;
        }
        let after = known.partition_point(|&k| k < i);
        c[i] = match (after.checked_sub(1).map(|b| known[b]), known.get(after)) {
            (Some(a), Some(&b)) => c[a] + (c[b] - c[a]) * (i - a) as f64 / (b - a) as f64,
            (Some(a), None) => c[a],
            (None, Some(&b)) => c[b],
            (None, None) => unreachable!(),
        };
    }
    true
}
