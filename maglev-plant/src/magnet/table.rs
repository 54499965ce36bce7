//! Look-up tables F(theta, delta) and psi(theta, delta) of the hybrid-excited support magnet
//! (paper section III.B.1, Figs. 3-6) and the magnet model that interpolates them.
//!
//! A [`MagnetTable`] holds the lift force F \[N\] and the flux linkage psi \[Wb\] on a rectilinear
//! grid of current linkage theta \[A\] and air gap delta \[m\]. It comes from the magnetic
//! equivalent circuit ([`MagnetTable::from_circuit`]), from a JSON table file or from a CSV
//! grid as FE tools export it. [`TableMagnet`] interpolates it with a bicubic spline
//! (tensor product of not-a-knot cubic splines, C2; module `bicubic`) and returns F, psi
//! and their partial derivatives as the derivatives of that interpolant, so that
//! `dpsi/dtheta`, `dpsi/ddelta` (paper eq. 3, Figs. 5, 6) and `dF/dtheta`, `dF/ddelta`
//! (controller design) are consistent with F and psi. The guidance force is the linear law of
//! the default design, `f_y = -k_y eps` with `k_y = pi F / (4 a)`.
//!
//! The JSON and CSV formats are described in `docs/formats.md`, "Magnet table"; unknown
//! fields are errors, and [`MagnetTable::write_json`] writes the JSON format.

use std::cmp::Ordering;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

use maglev_geometry::{Document, Field, InputError, Num};

use super::bicubic::{cell_coefficients, Axis, CellPair, PlantCell};
use super::circuit::CircuitParameters;
use super::{
    FluxSecondDerivatives, MagnetInput, MagnetModel, MagnetOutput, OutOfRange, PlantMagnetOutput,
};

/// The value of the optional `format` field of a JSON table file.
pub const TABLE_FORMAT: &str = "maglev-magnet-table";

/// A JSON table file as written (module documentation); [`MagnetTable::from_document`] checks
/// its values.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct MagnetTableFormat {
    /// `"maglev-magnet-table"`, if given.
    #[serde(default)]
    pub format: Option<String>,
    /// 1, if given.
    #[serde(default)]
    pub version: Option<u64>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// Turns N of the coil (> 0).
    pub turns: f64,
    /// Coil resistance R \[Ohm\] (>= 0).
    pub resistance: f64,
    /// Pole width a \[m\] (> 0), the reach of the magnet's guidance.
    pub pole_width: f64,
    /// What to do with an input outside the grid.
    pub out_of_range: OutOfRangePolicy,
    /// Current-linkage nodes theta \[A\], increasing.
    #[serde(default)]
    pub theta: Option<Vec<f64>>,
    /// Air-gap nodes delta \[m\], increasing and positive.
    #[serde(default)]
    pub delta: Option<Vec<f64>>,
    /// Lift force F \[N\], one row per theta node, one value per delta node.
    #[serde(default, rename = "F")]
    pub force: Option<Vec<Vec<f64>>>,
    /// Flux linkage psi \[Wb\], laid out as `F`.
    #[serde(default)]
    pub psi: Option<Vec<Vec<f64>>>,
    /// A CSV grid file instead of the arrays, relative to this file.
    #[serde(default)]
    pub csv: Option<String>,
}

/// What a table magnet does with an input outside its grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "lowercase")]
pub enum OutOfRangePolicy {
    /// Return [`OutOfRange`] (file value `"error"`).
    #[default]
    Error,
    /// Clamp the input to the grid and set [`MagnetOutput::clamped`] (file value `"clamp"`).
    Clamp,
}

impl OutOfRangePolicy {
    /// The policy of a file value, `"error"` or `"clamp"`.
    pub fn from_name(name: &str) -> Option<OutOfRangePolicy> {
        [OutOfRangePolicy::Error, OutOfRangePolicy::Clamp].into_iter().find(|p| p.as_str() == name)
    }

    /// The file value, `"error"` or `"clamp"`.
    pub fn as_str(self) -> &'static str {
        match self {
            OutOfRangePolicy::Error => "error",
            OutOfRangePolicy::Clamp => "clamp",
        }
    }
}

/// The data of a table other than the grid: coil, pole width and out-of-range policy.
#[derive(Debug, Clone, PartialEq)]
pub struct TableInfo {
    /// Free-text description (origin of the data).
    pub description: String,
    /// Number of turns N \[-\].
    pub turns: f64,
    /// Coil resistance R \[ohm\].
    pub resistance: f64,
    /// Pole width a \[m\], for the guidance law `k_y = pi F / (4 a)`.
    pub pole_width: f64,
    /// Out-of-range policy.
    pub out_of_range: OutOfRangePolicy,
}

impl Default for TableInfo {
    /// N, R, a of the default hybrid magnet (the default design), policy "error".
    fn default() -> Self {
        let p = CircuitParameters::default();
        TableInfo {
            description: String::new(),
            turns: p.turns,
            resistance: p.resistance,
            pole_width: p.pole_width,
            out_of_range: OutOfRangePolicy::Error,
        }
    }
}

/// A regular grid for generating a table: `theta_min..=theta_max` in steps of `theta_step`
/// \[A\], `delta_min..=delta_max` in steps of `delta_step` \[m\].
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct TableGrid {
    /// First theta node \[A\]; default -4000.
    pub theta_min: f64,
    /// Last theta node \[A\]; default 6000.
    pub theta_max: f64,
    /// theta spacing \[A\]; default 100.
    pub theta_step: f64,
    /// First delta node \[m\]; default 0.5e-3.
    pub delta_min: f64,
    /// Last delta node \[m\]; default 6.0e-3.
    pub delta_max: f64,
    /// delta spacing \[m\]; default 0.1e-3.
    pub delta_step: f64,
}

impl Default for TableGrid {
    /// The default grid of the default design: theta in \[-4000, 6000\] A step 100, delta in
    /// \[0.5, 6.0\] mm step 0.1 mm (101 x 56 nodes).
    fn default() -> Self {
        TableGrid {
            theta_min: -4000.0,
            theta_max: 6000.0,
            theta_step: 100.0,
            delta_min: 0.5e-3,
            delta_max: 6.0e-3,
            delta_step: 0.1e-3,
        }
    }
}

/// Rounds to 13 significant digits, so that generated nodes such as 0.5e-3 + 20 * 0.1e-3 are
/// the doubles nearest to their decimal values.
fn snap(x: f64) -> f64 {
    format!("{x:.12e}").parse().unwrap_or(x)
}

/// The most nodes a computed table grid may have (theta nodes times delta nodes; the default
/// grid has 5 656).
pub const MAX_GRID_NODES: usize = 1_000_000;

/// Why a magnet table, or the grid it is computed on, cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TableError {
    /// A grid range that is empty, not a multiple of its step, or has too many nodes.
    #[error("{0}")]
    Grid(String),
    /// A value of the table out of its domain: the field (`theta[3]`, `force[2][5]`, `turns`)
    /// and the reason.
    #[error("{field}: {reason}")]
    Invalid {
        /// Which value.
        field: String,
        /// Why.
        reason: String,
    },
    /// The magnetic circuit has no solution at a node of the grid.
    #[error("{0}")]
    Circuit(#[source] OutOfRange),
}

/// Why a grid of `nt` theta by `nd` delta nodes is refused.
fn too_many_nodes(nt: usize, nd: usize) -> String {
    format!(
        "the grid has {nt} theta x {nd} delta = {} nodes, more than the limit of {MAX_GRID_NODES}",
        nt.saturating_mul(nd)
    )
}

fn axis_nodes(name: &str, min: f64, max: f64, step: f64) -> Result<Vec<f64>, TableError> {
    axis_node_values(name, min, max, step).map_err(TableError::Grid)
}

fn axis_node_values(name: &str, min: f64, max: f64, step: f64) -> Result<Vec<f64>, String> {
    if !(min.is_finite() && max.is_finite() && step.is_finite() && step > 0.0 && max > min) {
        return Err(format!("{name} grid: need finite min < max and step > 0"));
    }
    let intervals = ((max - min) / step).round();
    if !(intervals < MAX_GRID_NODES as f64) {
        return Err(format!(
            "{name} grid: ({} - {}) / {} is {} intervals, more than a grid of at most \
             {MAX_GRID_NODES} nodes can hold",
            Num(max),
            Num(min),
            Num(step),
            // The span of -1e308 to 1e308 is beyond the doubles.
            if intervals.is_finite() { format!("{intervals:.3e}") } else { "too many".into() }
        ));
    }
    if ((min + intervals * step) - max).abs() > 1e-6 * step {
        return Err(format!(
            "{name} grid: max - min = {} is not a multiple of step {}",
            Num(max - min),
            Num(step)
        ));
    }
    let n = intervals as usize + 1;
    Ok((0..n).map(|k| if k + 1 == n { max } else { snap(min + k as f64 * step) }).collect())
}

impl TableGrid {
    /// The theta and delta nodes; an error if a range is empty or not a multiple of its step.
    pub fn nodes(&self) -> Result<(Vec<f64>, Vec<f64>), TableError> {
        let theta = axis_nodes("theta", self.theta_min, self.theta_max, self.theta_step)?;
        let delta = axis_nodes("delta", self.delta_min, self.delta_max, self.delta_step)?;
        if theta.len() * delta.len() > MAX_GRID_NODES {
            return Err(TableError::Grid(too_many_nodes(theta.len(), delta.len())));
        }
        Ok((theta, delta))
    }

    /// Checks a grid read from a file (`at` is where it is): fields `theta_min`, `theta_max`,
    /// `theta_step` \[A\], `delta_min`, `delta_max`, `delta_step` \[m\], all optional (defaults
    /// of [`TableGrid::default`]), whose nodes [`TableGrid::nodes`] accepts.
    pub fn check(&self, at: &Field<'_>) -> Result<(), InputError> {
        self.nodes().map(|_| ()).map_err(|e| at.error(e.to_string()))
    }
}

/// Lift force and flux linkage of a magnet on a (theta, delta) grid; see the module
/// documentation for the file formats.
#[derive(Debug, Clone, PartialEq)]
pub struct MagnetTable {
    info: TableInfo,
    theta: Vec<f64>,
    delta: Vec<f64>,
    force: Vec<f64>,
    flux_linkage: Vec<f64>,
    spline: SplineCache,
}

/// The spline coefficients of a table's cells, computed by the first [`MagnetTable::model`]
/// and shared by every model built from the table afterwards: a scenario read once and run
/// many times (a benchmark, a parameter study) pays for them once. They depend only on the
/// grid and the values, which do not change after construction. Two layouts of the same
/// coefficients: one for [`MagnetModel::evaluate`], one for
/// [`MagnetModel::evaluate_for_plant`].
#[derive(Clone, Default)]
struct SplineCache(std::sync::OnceLock<SplineCells>);

/// The spline coefficients of every cell in both layouts.
type SplineCells = (std::sync::Arc<[CellPair]>, std::sync::Arc<[PlantCell]>);

impl PartialEq for SplineCache {
    /// Derived data: equal tables have equal splines.
    fn eq(&self, _: &SplineCache) -> bool {
        true
    }
}

impl std::fmt::Debug for SplineCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.get().is_some() { "SplineCache(computed)" } else { "SplineCache" })
    }
}

/// The largest spline coefficient a table may have (in the units of its values per power of
/// the node offsets): the sums and derivatives of an evaluation stay far from overflow.
const MAX_SPLINE_COEFFICIENT: f64 = 1e300;

/// A validation failure: the field (JSON path) and the reason.
type Invalid = (String, String);

fn check_axis(name: &str, nodes: &[f64], positive: bool) -> Result<(), Invalid> {
    if nodes.len() < 4 {
        return Err((
            name.to_string(),
            format!("at least 4 nodes are needed for bicubic interpolation, found {}", nodes.len()),
        ));
    }
    for (k, &x) in nodes.iter().enumerate() {
        if !x.is_finite() {
            return Err((format!("{name}[{k}]"), "number is not finite".into()));
        }
        if positive && x <= 0.0 {
            return Err((
                format!("{name}[{k}]"),
                format!("air gaps must be positive, found {}", Num(x)),
            ));
        }
        if k > 0 && x <= nodes[k - 1] {
            return Err((
                format!("{name}[{k}]"),
                format!("axis must be strictly increasing: {x} follows {}", nodes[k - 1]),
            ));
        }
    }
    Ok(())
}

fn check_info(info: &TableInfo) -> Result<(), Invalid> {
    let bad = |f: &str, r: String| Err((f.to_string(), r));
    if !(info.turns > 0.0 && info.turns.is_finite()) {
        return bad("turns", format!("must be positive, found {}", Num(info.turns)));
    }
    if !(info.resistance >= 0.0 && info.resistance.is_finite()) {
        return bad("resistance", format!("must not be negative, found {}", Num(info.resistance)));
    }
    if !(info.pole_width > 0.0 && info.pole_width.is_finite()) {
        return bad("pole_width", format!("must be positive, found {}", Num(info.pole_width)));
    }
    Ok(())
}

impl MagnetTable {
    /// A table from its parts: `force[i * delta.len() + j] = F(theta[i], delta[j])` \[N\],
    /// `flux_linkage` \[Wb\] likewise; `theta` \[A\] and `delta` \[m\] strictly increasing with at
    /// least 4 nodes, `delta > 0`, all values finite.
    pub fn new(
        info: TableInfo,
        theta: Vec<f64>,
        delta: Vec<f64>,
        force: Vec<f64>,
        flux_linkage: Vec<f64>,
    ) -> Result<MagnetTable, TableError> {
        let table =
            MagnetTable { info, theta, delta, force, flux_linkage, spline: SplineCache::default() };
        table.validate().map_err(|(field, reason)| TableError::Invalid { field, reason })?;
        Ok(table)
    }

    fn validate(&self) -> Result<(), Invalid> {
        check_info(&self.info)?;
        check_axis("theta", &self.theta, false)?;
        check_axis("delta", &self.delta, true)?;
        let (nt, nd) = (self.theta.len(), self.delta.len());
        // The spline takes 512 bytes a node: a table read from a file has the limit of a
        // computed one.
        if nt.saturating_mul(nd) > MAX_GRID_NODES {
            return Err(("theta".into(), too_many_nodes(nt, nd)));
        }
        for (name, v) in [("F", &self.force), ("psi", &self.flux_linkage)] {
            if v.len() != nt * nd {
                return Err((
                    name.into(),
                    format!("expected {} values, found {}", nt * nd, v.len()),
                ));
            }
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err((
                    format!("{name}[{}][{}]", k / nd, k % nd),
                    "number is not finite".into(),
                ));
            }
        }
        // Finite values can still give a spline that is not: values near the largest double,
        // or nodes so close that the slopes overflow. Its coefficients (computed once here, for
        // every model of the table) must leave room for the evaluation's sums and derivatives.
        let (cells, _) = self.spline.0.get_or_init(|| TableMagnet::cells(self));
        let (largest_f, largest_psi) = cells
            .iter()
            .map(CellPair::largest)
            .fold((0.0f64, 0.0f64), |(f, p), (a, b)| (f.max(a), p.max(b)));
        for (name, largest) in [("F", largest_f), ("psi", largest_psi)] {
            if !(largest <= MAX_SPLINE_COEFFICIENT) {
                return Err((
                    name.into(),
                    "the spline through these values has coefficients beyond the range of \
                     64-bit floats (values too large, or nodes too close together)"
                        .into(),
                ));
            }
        }
        Ok(())
    }

    /// Tabulates the magnetic equivalent circuit at `eps = 0` on `grid`. The table's N, R, a
    /// are those of the circuit; its policy is `policy`.
    pub fn from_circuit(
        params: &CircuitParameters,
        grid: &TableGrid,
        policy: OutOfRangePolicy,
    ) -> Result<MagnetTable, TableError> {
        let (theta, delta) = grid.nodes()?;
        let mut force = Vec::with_capacity(theta.len() * delta.len());
        let mut flux_linkage = Vec::with_capacity(theta.len() * delta.len());
        for &t in &theta {
            for &d in &delta {
                let s = params.solve(t, d, 0.0).map_err(TableError::Circuit)?;
                force.push(s.lift_force);
                flux_linkage.push(s.flux_linkage);
            }
        }
        let info = TableInfo {
            description: format!("magnetic equivalent circuit (the default design), {params:?}"),
            turns: params.turns,
            resistance: params.resistance,
            pole_width: params.pole_width,
            out_of_range: policy,
        };
        MagnetTable::new(info, theta, delta, force, flux_linkage)
    }

    /// Coil, pole width and policy.
    pub fn info(&self) -> &TableInfo {
        &self.info
    }

    /// Changes the out-of-range policy.
    pub fn set_out_of_range(&mut self, policy: OutOfRangePolicy) {
        self.info.out_of_range = policy;
    }

    /// theta nodes \[A\].
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// delta nodes \[m\].
    pub fn delta(&self) -> &[f64] {
        &self.delta
    }

    /// Lift forces \[N\], `force()[i * delta().len() + j] = F(theta[i], delta[j])`.
    pub fn force(&self) -> &[f64] {
        &self.force
    }

    /// Flux linkages \[Wb\], laid out like [`MagnetTable::force`].
    pub fn flux_linkage(&self) -> &[f64] {
        &self.flux_linkage
    }

    /// `(F [N], psi [Wb])` at node `(theta[i], delta[j])`.
    pub fn node(&self, i: usize, j: usize) -> (f64, f64) {
        let k = i * self.delta.len() + j;
        (self.force[k], self.flux_linkage[k])
    }

    /// The interpolating magnet model.
    pub fn model(&self) -> TableMagnet {
        TableMagnet::new(self)
    }

    /// Reads a JSON table file (module documentation).
    pub fn read(path: &Path) -> Result<MagnetTable, InputError> {
        MagnetTable::from_document(&Document::read(path)?)
    }

    /// Parses a JSON table from text; `file` names it in errors and anchors a relative `csv`
    /// path.
    pub fn from_json_str(file: &Path, text: &str) -> Result<MagnetTable, InputError> {
        MagnetTable::from_document(&Document::parse(file, text)?)
    }

    /// Reads a table from a parsed JSON document.
    pub fn from_document(doc: &Document) -> Result<MagnetTable, InputError> {
        let file: MagnetTableFormat = doc.deserialize()?;
        let top = doc.top();
        if let Some(format) = &file.format {
            if format != TABLE_FORMAT {
                return Err(top.child("format").error(format!("expected \"{TABLE_FORMAT}\"")));
            }
        }
        if file.version.is_some_and(|v| v != 1) {
            return Err(top
                .child("version")
                .error("unsupported version (this program reads version 1)"));
        }
        let info = TableInfo {
            description: file.description.unwrap_or_default(),
            turns: top.child("turns").positive(file.turns)?,
            resistance: top.child("resistance").non_negative(file.resistance)?,
            pole_width: top.child("pole_width").positive(file.pole_width)?,
            out_of_range: file.out_of_range,
        };
        if let Some(csv) = &file.csv {
            let given = [
                ("theta", file.theta.is_some()),
                ("delta", file.delta.is_some()),
                ("F", file.force.is_some()),
                ("psi", file.psi.is_some()),
            ];
            if let Some((key, _)) = given.iter().find(|(_, given)| *given) {
                return Err(top.child(key).error("give either `csv` or the grid arrays, not both"));
            }
            let dir = doc.file().parent().unwrap_or(Path::new(""));
            return MagnetTable::read_csv(&dir.join(csv), info);
        }
        let required = |key: &str| top.child(key).error("missing required field (or give `csv`)");
        let theta = file.theta.ok_or_else(|| required("theta"))?;
        let delta = file.delta.ok_or_else(|| required("delta"))?;
        let to_err = |(field, reason): Invalid| doc.error(&field, reason);
        check_axis("theta", &theta, false).map_err(to_err)?;
        check_axis("delta", &delta, true).map_err(to_err)?;
        let mut values = [Vec::new(), Vec::new()];
        let grids = [("F", file.force), ("psi", file.psi)];
        for ((name, grid), out) in grids.into_iter().zip(values.iter_mut()) {
            let rows = grid.ok_or_else(|| required(name))?;
            let at = top.child(name);
            if rows.len() != theta.len() {
                return Err(at.error(format!(
                    "expected {} rows (one per theta node), found {}",
                    theta.len(),
                    rows.len()
                )));
            }
            for (i, row) in rows.into_iter().enumerate() {
                if row.len() != delta.len() {
                    return Err(at.item(i).error(format!(
                        "expected {} numbers (one per delta node), found {}",
                        delta.len(),
                        row.len()
                    )));
                }
                out.extend(row);
            }
        }
        let [force, flux_linkage] = values;
        let table =
            MagnetTable { info, theta, delta, force, flux_linkage, spline: SplineCache::default() };
        table.validate().map_err(to_err)?;
        Ok(table)
    }

    /// Reads a CSV grid file (module documentation) with the given coil, pole width and policy.
    pub fn read_csv(path: &Path, info: TableInfo) -> Result<MagnetTable, InputError> {
        let text = maglev_geometry::read_text(path)?;
        MagnetTable::from_csv_str(path, &text, info)
    }

    /// Parses a CSV grid from text; `file` names it in errors.
    pub fn from_csv_str(
        file: &Path,
        text: &str,
        info: TableInfo,
    ) -> Result<MagnetTable, InputError> {
        let err = |field: String, reason: String| InputError::new(file, field, reason);
        check_info(&info).map_err(|(f, r)| err(f, r))?;
        const COLUMNS: [&str; 4] = ["theta", "delta", "F", "psi"];
        let text = crate::csv_text::CsvText::new(text, &['#', '%']);
        let mut records = text.records();
        let csv_error = |e: csv::Error| {
            let (line, reason) = crate::csv_text::csv_error(&e);
            err(line, reason)
        };
        let Some(first) = records.next() else {
            return Err(err(
                String::new(),
                "empty file: expected a header `theta,delta,F,psi`".into(),
            ));
        };
        let (hline, header) = first.map_err(csv_error)?;
        // A name quoted after a blank (`psi, "F"`) is not a quoted field to RFC 4180, but FE
        // tools write them and this reader always took them.
        let unquote = |s: &'_ str| -> String {
            let inner = s.strip_prefix('"').and_then(|s| s.strip_suffix('"'));
            inner.map_or(s, str::trim).to_string()
        };
        // order[c] = index of the value for COLUMNS[c] in a row.
        let mut order = [usize::MAX; 4];
        for (k, name) in header.iter().map(unquote).enumerate() {
            match COLUMNS.iter().position(|c| *c == name) {
                Some(c) if order[c] == usize::MAX => order[c] = k,
                Some(_) => {
                    return Err(err(
                        format!("line {hline}"),
                        format!("column `{name}` appears twice"),
                    ))
                }
                None => {
                    return Err(err(
                        format!("line {hline}"),
                        format!(
                            "unknown column `{name}` in the header (expected theta,delta,F,psi)"
                        ),
                    ))
                }
            }
        }
        if let Some(c) = order.iter().position(|&o| o == usize::MAX) {
            return Err(err(
                format!("line {hline}"),
                format!("the header lacks the column `{}`", COLUMNS[c]),
            ));
        }
        // rows: (line, [theta, delta, F, psi]).
        let mut rows: Vec<(u64, [f64; 4])> = Vec::new();
        for record in records {
            let (line, fields) = record.map_err(csv_error)?;
            if fields.len() != 4 {
                return Err(err(
                    format!("line {line}"),
                    format!("expected 4 values, found {}", fields.len()),
                ));
            }
            let mut row = [0.0; 4];
            for (c, name) in COLUMNS.iter().enumerate() {
                row[c] = crate::csv_text::number(&fields[order[c]], line, name)
                    .map_err(|(field, reason)| err(field, reason))?;
            }
            rows.push((line, row));
        }
        let theta = distinct(rows.iter().map(|r| r.1[0]));
        let delta = distinct(rows.iter().map(|r| r.1[1]));
        for (name, axis) in [("theta", &theta), ("delta", &delta)] {
            if axis.len() < 4 {
                return Err(err(
                    String::new(),
                    format!(
                        "the grid has {} distinct {name} values; bicubic interpolation needs \
                         at least 4",
                        axis.len()
                    ),
                ));
            }
        }
        if let Some(&(line, _)) = rows.iter().find(|r| r.1[1] <= 0.0) {
            return Err(err(
                format!("line {line}, column delta"),
                "air gaps must be positive".into(),
            ));
        }
        let (nt, nd) = (theta.len(), delta.len());
        if nt.saturating_mul(nd) > MAX_GRID_NODES {
            return Err(err(String::new(), too_many_nodes(nt, nd)));
        }
        // One line per node. Far more nodes than lines (scattered values) is refused before the
        // grid is allocated, so that its size stays in proportion to the file's; a few missing
        // nodes are named below.
        if nt.saturating_mul(nd) > 2 * rows.len() {
            return Err(err(
                String::new(),
                format!(
                    "not a regular grid: {} lines for {nt} distinct theta x {nd} distinct delta \
                     values (a regular grid has one line per node)",
                    rows.len()
                ),
            ));
        }
        let mut seen: Vec<u64> = vec![0; nt * nd];
        let mut force = vec![0.0; nt * nd];
        let mut flux_linkage = vec![0.0; nt * nd];
        for &(line, r) in &rows {
            let k = index_of(&theta, r[0]) * nd + index_of(&delta, r[1]);
            if seen[k] != 0 {
                return Err(err(
                    format!("line {line}"),
                    format!(
                        "duplicate grid node theta = {}, delta = {} (also on line {})",
                        r[0], r[1], seen[k]
                    ),
                ));
            }
            seen[k] = line;
            force[k] = r[2];
            flux_linkage[k] = r[3];
        }
        if let Some(k) = seen.iter().position(|&s| s == 0) {
            return Err(err(
                String::new(),
                format!(
                    "not a regular grid: no line for the node theta = {}, delta = {} ({} lines \
                     for {} distinct theta x {} distinct delta values)",
                    theta[k / nd],
                    delta[k % nd],
                    rows.len(),
                    nt,
                    nd
                ),
            ));
        }
        let table =
            MagnetTable { info, theta, delta, force, flux_linkage, spline: SplineCache::default() };
        table.validate().map_err(|(f, r)| err(f, r))?;
        Ok(table)
    }

    /// The table in its JSON format (docs/formats.md, "Magnet table"; numbers round-trip
    /// exactly).
    pub fn to_json_string(&self) -> String {
        let list = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
        let nd = self.delta.len();
        let matrix = |v: &[f64]| {
            v.chunks(nd).map(|row| format!("    [{}]", list(row))).collect::<Vec<_>>().join(",\n")
        };
        let mut s = String::new();
        let _ = write!(
            s,
            "{{\n  \"format\": \"{TABLE_FORMAT}\",\n  \"version\": 1,\n  \"description\": {},\n  \
             \"turns\": {:?},\n  \"resistance\": {:?},\n  \"pole_width\": {:?},\n  \
             \"out_of_range\": \"{}\",\n  \"theta\": [{}],\n  \"delta\": [{}],\n  \
             \"F\": [\n{}\n  ],\n  \"psi\": [\n{}\n  ]\n}}\n",
            serde_json::Value::String(self.info.description.clone()),
            self.info.turns,
            self.info.resistance,
            self.info.pole_width,
            self.info.out_of_range.as_str(),
            list(&self.theta),
            list(&self.delta),
            matrix(&self.force),
            matrix(&self.flux_linkage),
        );
        s
    }

    /// Writes the table as a JSON table file.
    pub fn write_json(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_json_string())
    }

    /// The table as a CSV grid `theta,delta,F,psi`, theta-major (numbers round-trip exactly).
    pub fn to_csv_string(&self) -> String {
        // The coil and policy travel with the grid, as comment lines the grid reader skips
        // ([`CsvTableHeader::parse`] reads them).
        let info = &self.info;
        let mut s = String::new();
        let _ = writeln!(s, "# turns = {:?}", info.turns);
        let _ = writeln!(s, "# resistance = {:?}", info.resistance);
        let _ = writeln!(s, "# pole_width = {:?}", info.pole_width);
        let _ = writeln!(s, "# out_of_range = {}", info.out_of_range.as_str());
        s.push_str("theta,delta,F,psi\n");
        for (i, t) in self.theta.iter().enumerate() {
            for (j, d) in self.delta.iter().enumerate() {
                let (f, p) = self.node(i, j);
                let _ = writeln!(s, "{t:?},{d:?},{f:?},{p:?}");
            }
        }
        s
    }

    /// Writes the table as a CSV grid.
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_csv_string())
    }
}

/// What a CSV grid's comment lines say of its coil: lines `# turns = 600`,
/// `# resistance = 6.5`, `# pole_width = 0.02`, `# out_of_range = clamp` (as
/// [`MagnetTable::to_csv_string`] writes them), each optional.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CsvTableHeader {
    /// Number of turns N.
    pub turns: Option<f64>,
    /// Coil resistance R \[ohm\].
    pub resistance: Option<f64>,
    /// Pole width a \[m\].
    pub pole_width: Option<f64>,
    /// Out-of-range policy.
    pub out_of_range: Option<OutOfRangePolicy>,
}

impl CsvTableHeader {
    /// Reads the `# key = value` comment lines of a CSV grid; `file` names it in errors (a
    /// value that is not a number, or an unknown policy).
    pub fn parse(file: &Path, text: &str) -> Result<CsvTableHeader, InputError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut header = CsvTableHeader::default();
        let mut seen: Vec<(&str, usize)> = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let Some(comment) = line.trim_start().strip_prefix('#') else { continue };
            let Some((key, value)) = comment.split_once('=') else { continue };
            let (key, value) = (key.trim(), value.trim());
            let err = |reason: String| InputError::new(file, key, reason).at(n + 1, 1);
            const KEYS: [&str; 4] = ["turns", "resistance", "pole_width", "out_of_range"];
            if KEYS.contains(&key) {
                // As a key given twice in a JSON object: which one was meant?
                if let Some((_, first)) = seen.iter().find(|(k, _)| *k == key) {
                    return Err(err(format!("given twice (first on line {first})")));
                }
                seen.push((key, n + 1));
            }
            // Checked here, where the line is known, with the limits of `check_info`.
            let number = |positive: bool| {
                let x = value.parse::<f64>().map_err(|_| err(format!("not a number: {value:?}")));
                match x? {
                    x if !x.is_finite() => Err(err("must be a finite number".into())),
                    x if x > 0.0 || (!positive && x == 0.0) => Ok(x),
                    x if positive => Err(err(format!("must be positive, found {}", Num(x)))),
                    x => Err(err(format!("must not be negative, found {}", Num(x)))),
                }
            };
            match key {
                "turns" => header.turns = Some(number(true)?),
                "resistance" => header.resistance = Some(number(false)?),
                "pole_width" => header.pole_width = Some(number(true)?),
                "out_of_range" => {
                    header.out_of_range =
                        Some(OutOfRangePolicy::from_name(value).ok_or_else(|| {
                            err(format!("expected clamp or error, found {value:?}"))
                        })?)
                }
                _ => {}
            }
        }
        Ok(header)
    }
}

/// The distinct values, sorted; values within 1e-9 of the span of the first one of a group
/// belong to that group.
fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(Ordering::Equal));
    let tol = match (v.first(), v.last()) {
        (Some(a), Some(b)) => 1e-9 * (b - a),
        _ => 0.0,
    };
    let mut out: Vec<f64> = Vec::new();
    for x in v {
        match out.last() {
            Some(&last) if x - last <= tol => {}
            _ => out.push(x),
        }
    }
    out
}

/// Index of the group of `x` in the output of [`distinct`].
fn index_of(axis: &[f64], x: f64) -> usize {
    axis.partition_point(|&a| a <= x).saturating_sub(1)
}

/// The hybrid-excited support magnet from a look-up table: bicubic spline interpolation of
/// F(theta, delta) and psi(theta, delta) with consistent partial derivatives, and the linear
/// guidance law `f_y = -k_y eps`, `k_y = pi F / (4 a)` (module documentation).
#[derive(Debug, Clone)]
pub struct TableMagnet {
    theta: Axis,
    delta: Axis,
    delta_cells: usize,
    /// Coefficients of F and psi per cell (kept together: one evaluation reads one contiguous
    /// 256-byte block), cell `(kt, kd)` at `kt * delta_cells + kd`.
    cells: std::sync::Arc<[CellPair]>,
    /// The same coefficients laid out for F, dpsi/dtheta and dpsi/ddelta only (the plant).
    plant_cells: std::sync::Arc<[PlantCell]>,
    turns: f64,
    resistance: f64,
    pole_width: f64,
    /// `-pi / (4 a)`: `f_y = guidance * F * eps`.
    guidance: f64,
    policy: OutOfRangePolicy,
}

impl From<&MagnetTable> for TableMagnet {
    fn from(t: &MagnetTable) -> TableMagnet {
        TableMagnet::new(t)
    }
}

impl TableMagnet {
    /// The model of `table`: the spline coefficients of every cell, computed on the first
    /// call for a table and shared afterwards.
    pub fn new(table: &MagnetTable) -> TableMagnet {
        let (cells, plant_cells) = table.spline.0.get_or_init(|| TableMagnet::cells(table)).clone();
        let a = table.info.pole_width;
        TableMagnet {
            theta: Axis::new(&table.theta),
            delta: Axis::new(&table.delta),
            delta_cells: table.delta.len() - 1,
            cells,
            plant_cells,
            turns: table.info.turns,
            resistance: table.info.resistance,
            pole_width: a,
            guidance: -PI / (4.0 * a),
            policy: table.info.out_of_range,
        }
    }

    /// The valid ranges `((theta_min, theta_max) [A], (delta_min, delta_max) [m])`.
    pub fn range(&self) -> ((f64, f64), (f64, f64)) {
        ((self.theta.min(), self.theta.max()), (self.delta.min(), self.delta.max()))
    }

    /// The out-of-range policy.
    pub fn policy(&self) -> OutOfRangePolicy {
        self.policy
    }

    /// Pole width a \[m\] of the guidance law.
    pub fn pole_width(&self) -> f64 {
        self.pole_width
    }

    fn limit(
        &self,
        input: &'static str,
        x: f64,
        min: f64,
        max: f64,
        clamped: &mut bool,
    ) -> Result<f64, OutOfRange> {
        if x >= min && x <= max {
            return Ok(x);
        }
        if x.is_nan() || self.policy == OutOfRangePolicy::Error {
            return Err(OutOfRange { input, value: x, min, max });
        }
        *clamped = true;
        Ok(x.clamp(min, max))
    }

    /// The out-of-range policy applied to `input` (the inputs checked in this order) and the
    /// cells located by binary search: `((kt, s), (kd, w), eps, clamped)` as
    /// [`TableMagnet::output`] takes them.
    #[allow(clippy::type_complexity)]
    #[inline(always)]
    fn limit_and_locate(
        &self,
        input: &MagnetInput,
    ) -> Result<((usize, f64), (usize, f64), f64, bool), OutOfRange> {
        let mut clamped = false;
        let ((t0, t1), (d0, d1)) = self.range();
        let a = self.pole_width;
        let theta = self.limit("current_linkage", input.current_linkage, t0, t1, &mut clamped)?;
        let delta = self.limit("air_gap", input.air_gap, d0, d1, &mut clamped)?;
        let eps = self.limit("lateral_offset", input.lateral_offset, -a, a, &mut clamped)?;
        Ok((self.theta.locate(theta), self.delta.locate(delta), eps, clamped))
    }

    /// [`MagnetModel::evaluate`] by the out-of-range policy and binary search, for the inputs
    /// the O(1) look-up does not take: outside the grid or `|eps| > a`, NaN, at the upper end
    /// of an axis, within rounding of a node, on non-uniform axes.
    #[cold]
    #[inline(never)]
    fn evaluate_general(&self, input: &MagnetInput) -> Result<MagnetOutput, OutOfRange> {
        let (t, d, eps, clamped) = self.limit_and_locate(input)?;
        Ok(self.output(t, d, eps, clamped))
    }

    /// [`TableMagnet::evaluate_general`] for the plant's outputs.
    #[cold]
    #[inline(never)]
    fn plant_general(&self, input: &MagnetInput) -> Result<PlantMagnetOutput, OutOfRange> {
        let (t, d, eps, clamped) = self.limit_and_locate(input)?;
        Ok(self.plant_output(t, d, eps, clamped))
    }

    /// The plant's outputs at offset `s` in theta cell `kt` and offset `w` in delta cell `kd`:
    /// bit for bit those of [`TableMagnet::output`] ([`PlantCell::eval`]).
    #[inline(always)]
    fn plant_output(
        &self,
        (kt, s): (usize, f64),
        (kd, w): (usize, f64),
        eps: f64,
        clamped: bool,
    ) -> PlantMagnetOutput {
        let (f, psi_t, psi_d) = self.plant_cells[kt * self.delta_cells + kd].eval(s, w);
        PlantMagnetOutput {
            lift_force: f,
            guidance_force: f * (self.guidance * eps),
            dflux_dcurrent_linkage: psi_t,
            dflux_dair_gap: psi_d,
            dflux_dlateral_offset: 0.0,
            clamped,
        }
    }

    /// The outputs at offset `s` in theta cell `kt` and offset `w` in delta cell `kd`.
    #[inline(always)]
    fn output(
        &self,
        (kt, s): (usize, f64),
        (kd, w): (usize, f64),
        eps: f64,
        clamped: bool,
    ) -> MagnetOutput {
        let (p, p_t, p_d) = self.cells[kt * self.delta_cells + kd].eval(s, w);
        let (f, psi) = p.lanes();
        let (f_t, psi_t) = p_t.lanes();
        let (f_d, psi_d) = p_d.lanes();
        // Guidance f_y = -k_y eps, k_y = pi F / (4 a).
        let c = self.guidance;
        let ce = c * eps;
        MagnetOutput {
            lift_force: f,
            guidance_force: f * ce,
            flux_linkage: psi,
            dforce_dcurrent_linkage: f_t,
            dforce_dair_gap: f_d,
            dforce_dlateral_offset: 0.0,
            dguidance_dcurrent_linkage: f_t * ce,
            dguidance_dair_gap: f_d * ce,
            dguidance_dlateral_offset: c * f,
            dflux_dcurrent_linkage: psi_t,
            dflux_dair_gap: psi_d,
            dflux_dlateral_offset: 0.0,
            clamped,
        }
    }
}

impl TableMagnet {
    /// The bicubic spline coefficients of every cell of `table`, in both layouts.
    fn cells(table: &MagnetTable) -> SplineCells {
        let cells = TableMagnet::cell_pairs(table);
        let plant = cells.iter().map(PlantCell::new).collect();
        (cells, plant)
    }

    /// The bicubic spline coefficients of every cell of `table`, for [`TableMagnet::output`].
    fn cell_pairs(table: &MagnetTable) -> std::sync::Arc<[CellPair]> {
        let f = cell_coefficients(&table.theta, &table.delta, &table.force);
        let p = cell_coefficients(&table.theta, &table.delta, &table.flux_linkage);
        let nd = table.delta.len();
        f.iter()
            .zip(&p)
            .enumerate()
            .map(|(k, (f, p))| {
                let (kt, kd) = (k / (nd - 1), k % (nd - 1));
                let ht = table.theta[kt + 1] - table.theta[kt];
                let hd = table.delta[kd + 1] - table.delta[kd];
                CellPair::new(f, p, ht, hd)
            })
            .collect()
    }

    /// The fast path: writes the outputs at an input inside the grid and the guidance law's
    /// range (O(1) cell look-ups) and returns true; false, writing nothing, otherwise.
    #[inline(always)]
    fn evaluate_inside(&self, input: &MagnetInput, output: &mut MagnetOutput) -> bool {
        let (Some(t), Some(d)) =
            (self.theta.guess(input.current_linkage), self.delta.guess(input.air_gap))
        else {
            return false;
        };
        let eps = input.lateral_offset;
        if !(eps.abs() <= self.pole_width) {
            return false;
        }
        *output = self.output(t, d, eps, false);
        true
    }

    /// [`TableMagnet::evaluate_inside`] for the plant's outputs.
    #[inline(always)]
    fn plant_inside(&self, input: &MagnetInput, output: &mut PlantMagnetOutput) -> bool {
        let Some(t) = self.theta.guess(input.current_linkage) else {
            return false;
        };
        let Some(d) = self.delta.guess(input.air_gap) else {
            return false;
        };
        let eps = input.lateral_offset;
        if !(eps.abs() <= self.pole_width) {
            return false;
        }
        *output = self.plant_output(t, d, eps, false);
        true
    }
}

impl MagnetModel for TableMagnet {
    fn evaluate(&self, input: MagnetInput) -> Result<MagnetOutput, OutOfRange> {
        let mut output = MagnetOutput::default();
        if self.evaluate_inside(&input, &mut output) {
            Ok(output)
        } else {
            self.evaluate_general(&input)
        }
    }

    fn evaluate_all(
        &self,
        inputs: &[MagnetInput],
        outputs: &mut [MagnetOutput],
    ) -> Result<(), (usize, OutOfRange)> {
        super::for_each_input(inputs, outputs, |input, output| {
            if !self.evaluate_inside(input, output) {
                *output = self.evaluate_general(input)?;
            }
            Ok(())
        })
    }

    /// The plant's outputs from coefficients laid out for them (`bicubic::PlantCell`): bit for bit
    /// the fields of [`MagnetModel::evaluate_all`], at about half its arithmetic.
    fn evaluate_for_plant(
        &self,
        inputs: &[MagnetInput],
        outputs: &mut [PlantMagnetOutput],
    ) -> Result<(), (usize, OutOfRange)> {
        super::for_each_input(inputs, outputs, |input, output| {
            if !self.plant_inside(input, output) {
                *output = self.plant_general(input)?;
            }
            Ok(())
        })
    }

    /// The second derivatives of the bicubic interpolant of psi(theta, delta) in the cell of
    /// the (clamped) input; psi does not depend on eps.
    fn flux_second_derivatives(
        &self,
        input: MagnetInput,
    ) -> Result<FluxSecondDerivatives, OutOfRange> {
        let ((kt, s), (kd, w), _, _) = self.limit_and_locate(&input)?;
        let (ss, st, tt) = self.cells[kt * self.delta_cells + kd].second_derivatives(s, w);
        Ok(FluxSecondDerivatives {
            theta_theta: ss[1],
            theta_gap: st[1],
            gap_gap: tt[1],
            ..FluxSecondDerivatives::default()
        })
    }

    fn turns(&self) -> f64 {
        self.turns
    }

    fn resistance(&self) -> f64 {
        self.resistance
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::magnet::bicubic::tests::{reference_eval, test_points, uniform_numbers};
    use crate::magnet::default_table;
    use std::path::PathBuf;

    /// A coarse table of the default circuit (fast to generate in debug builds).
    fn small_table(policy: OutOfRangePolicy) -> MagnetTable {
        let grid = TableGrid {
            theta_min: -3000.0,
            theta_max: 5000.0,
            theta_step: 500.0,
            delta_min: 0.5e-3,
            delta_max: 6.0e-3,
            delta_step: 0.5e-3,
        };
        MagnetTable::from_circuit(&CircuitParameters::default(), &grid, policy).unwrap()
    }

    fn input(t: f64, d: f64, e: f64) -> MagnetInput {
        MagnetInput { current_linkage: t, air_gap: d, lateral_offset: e }
    }

    /// Deterministic pseudo-random points inside the grid.
    fn points(table: &MagnetTable, n: usize) -> Vec<(f64, f64)> {
        let (t, d) = (table.theta(), table.delta());
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                (t[0] + next() * (t[t.len() - 1] - t[0]), d[0] + next() * (d[d.len() - 1] - d[0]))
            })
            .collect()
    }

    fn json_err(text: &str) -> InputError {
        MagnetTable::from_json_str(Path::new("magnet.json"), text).unwrap_err()
    }

    fn csv_err(text: &str) -> InputError {
        MagnetTable::from_csv_str(Path::new("fe.csv"), text, TableInfo::default()).unwrap_err()
    }

    /// A valid JSON table with `patch` applied to its top-level object.
    fn patched(patch: &str) -> String {
        let base = MagnetTable::new(
            TableInfo::default(),
            vec![0.0, 1.0, 2.0, 3.0],
            vec![1e-3, 2e-3, 3e-3, 4e-3],
            (0..16).map(|k| k as f64).collect(),
            (0..16).map(|k| 0.01 * k as f64).collect(),
        )
        .unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&base.to_json_string()).unwrap();
        let p: serde_json::Value = serde_json::from_str(patch).unwrap();
        for (k, x) in p.as_object().unwrap() {
            if x.is_null() {
                v.as_object_mut().unwrap().remove(k);
            } else {
                v[k] = x.clone();
            }
        }
        v.to_string()
    }

    #[test]
    fn models_of_one_table_share_their_spline_and_follow_its_policy() {
        let mut table = small_table(OutOfRangePolicy::Error);
        let first = table.model();
        let copy = table.clone();
        table.set_out_of_range(OutOfRangePolicy::Clamp);
        let second = table.model();
        assert!(std::sync::Arc::ptr_eq(&first.cells, &second.cells));
        assert!(std::sync::Arc::ptr_eq(&first.cells, &copy.model().cells));
        // A table built afresh computes its own spline, with the same values.
        let fresh = small_table(OutOfRangePolicy::Clamp).model();
        assert!(!std::sync::Arc::ptr_eq(&first.cells, &fresh.cells));
        // The policy is the table's at the time the model is built.
        let outside = input(9000.0, 3e-3, 0.0);
        assert!(first.evaluate(outside).is_err());
        assert!(second.evaluate(outside).unwrap().clamped);
        for (t, d) in points(&table, 20) {
            let x = input(t, d, 1e-3);
            assert_eq!(first.evaluate(x), second.evaluate(x));
            assert_eq!(fresh.evaluate(x), second.evaluate(x));
        }
    }

    #[test]
    fn evaluate_all_equals_evaluate_one_by_one_and_names_the_first_bad_input() {
        for policy in [OutOfRangePolicy::Error, OutOfRangePolicy::Clamp] {
            let table = small_table(policy);
            let m = table.model();
            // Inside the grid, on its edges and outside it (clamped or rejected).
            let mut inputs: Vec<MagnetInput> =
                points(&table, 40).into_iter().map(|(t, d)| input(t, d, 1e-3)).collect();
            inputs.push(input(table.theta()[0], table.delta()[0], 0.0));
            inputs.push(input(5000.0, 6.0e-3, -2e-3));
            inputs.push(input(7000.0, 3.0e-3, 0.0));
            inputs.push(input(0.0, 8.0e-3, 0.0));
            let mut outputs = vec![MagnetOutput::default(); inputs.len()];
            let result = m.evaluate_all(&inputs, &mut outputs);
            let first_bad = inputs.iter().position(|i| m.evaluate(*i).is_err());
            match (result, first_bad) {
                (Ok(()), None) => {
                    for (i, o) in inputs.iter().zip(&outputs) {
                        assert_eq!(*o, m.evaluate(*i).unwrap());
                    }
                }
                (Err((k, e)), Some(j)) => {
                    assert_eq!(k, j);
                    assert_eq!(e, m.evaluate(inputs[j]).unwrap_err());
                    for (i, o) in inputs[..j].iter().zip(&outputs) {
                        assert_eq!(*o, m.evaluate(*i).unwrap());
                    }
                }
                (r, j) => panic!("{policy:?}: evaluate_all gave {r:?}, one by one fails at {j:?}"),
            }
            assert_eq!(first_bad.is_some(), policy == OutOfRangePolicy::Error);
        }
    }

    #[test]
    fn interpolant_is_exact_at_the_nodes() {
        let table = small_table(OutOfRangePolicy::Error);
        let m = table.model();
        for (i, &t) in table.theta().iter().enumerate() {
            for (j, &d) in table.delta().iter().enumerate() {
                let o = m.evaluate(input(t, d, 0.0)).unwrap();
                let (f, p) = table.node(i, j);
                let last = i + 1 == table.theta().len() || j + 1 == table.delta().len();
                let tol = if last { 1e-12 } else { 0.0 };
                assert!((o.lift_force - f).abs() <= tol * f.abs().max(1.0), "F at node ({i}, {j})");
                assert!(
                    (o.flux_linkage - p).abs() <= tol * p.abs().max(1e-3),
                    "psi at node ({i}, {j})"
                );
                assert!(!o.clamped);
            }
        }
    }

    #[test]
    fn partial_derivatives_are_those_of_the_interpolant() {
        let table = small_table(OutOfRangePolicy::Error);
        let m = table.model();
        let ev = |t: f64, d: f64| m.evaluate(input(t, d, 0.0)).unwrap();
        let (ht, hd) = (1e-2, 1e-9);
        for (t, d) in points(&table, 200) {
            let o = ev(t, d);
            let (tp, tm) = (ev(t + ht, d), ev(t - ht, d));
            let (dp, dm) = (ev(t, d + hd), ev(t, d - hd));
            let checks = [
                (
                    "dF/dtheta",
                    o.dforce_dcurrent_linkage,
                    (tp.lift_force - tm.lift_force) / (2.0 * ht),
                    1.0,
                ),
                ("dF/ddelta", o.dforce_dair_gap, (dp.lift_force - dm.lift_force) / (2.0 * hd), 1e3),
                (
                    "dpsi/dtheta",
                    o.dflux_dcurrent_linkage,
                    (tp.flux_linkage - tm.flux_linkage) / (2.0 * ht),
                    1e-5,
                ),
                (
                    "dpsi/ddelta",
                    o.dflux_dair_gap,
                    (dp.flux_linkage - dm.flux_linkage) / (2.0 * hd),
                    10.0,
                ),
            ];
            for (name, analytic, numeric, scale) in checks {
                assert!(
                    (analytic - numeric).abs() <= 1e-6 * (analytic.abs() + scale),
                    "{name} at ({t}, {d}): {analytic:e} vs {numeric:e}"
                );
            }
        }
    }

    #[test]
    fn interpolant_follows_the_circuit_between_nodes() {
        // Accuracy of the default-resolution table at the cell centres, against direct
        // circuit solutions (away from theta = -theta_pm where F and psi change sign).
        let p = CircuitParameters::default();
        let grid = TableGrid { theta_min: -2000.0, theta_max: 6000.0, ..TableGrid::default() };
        let table = MagnetTable::from_circuit(&p, &grid, OutOfRangePolicy::Error).unwrap();
        let m = table.model();
        let (mut ef, mut ep) = (0.0f64, 0.0f64);
        for w in table.theta().windows(2) {
            for v in table.delta().windows(2) {
                let (t, d) = (0.5 * (w[0] + w[1]), 0.5 * (v[0] + v[1]));
                let s = p.solve(t, d, 0.0).unwrap();
                let o = m.evaluate(input(t, d, 0.0)).unwrap();
                ef = ef.max((o.lift_force - s.lift_force).abs() / s.lift_force.abs().max(10.0));
                ep = ep.max((o.flux_linkage - s.flux_linkage).abs() / s.flux_linkage.abs());
            }
        }
        eprintln!("max relative interpolation error at cell centres: F {ef:.2e}, psi {ep:.2e}");
        assert!(ef < 1e-3 && ep < 1e-3);
        // Reciprocity holds for the interpolant up to the interpolation error.
        for (t, d) in [(0.0, 2.5e-3), (2000.0, 1.2e-3), (-1000.0, 4.4e-3)] {
            let o = m.evaluate(input(t, d, 0.0)).unwrap();
            let (l, r) = (table.info().turns * o.dforce_dcurrent_linkage, -o.dflux_dair_gap);
            assert!((l - r).abs() < 1e-3 * r.abs(), "{l} vs {r}");
        }
    }

    #[test]
    fn json_and_csv_give_identical_models() {
        let table = small_table(OutOfRangePolicy::Clamp);
        let from_json =
            MagnetTable::from_json_str(Path::new("t.json"), &table.to_json_string()).unwrap();
        assert_eq!(from_json, table, "the JSON writer and reader round-trip exactly");
        // CSV rows in a scrambled order, columns permuted, with comments as FE tools write.
        let csv = table.to_csv_string();
        // The coil travels in the comment lines above the header.
        let header = CsvTableHeader::parse(Path::new("t.csv"), &csv).unwrap();
        assert_eq!(header.turns, Some(table.info().turns));
        assert_eq!(header.resistance, Some(table.info().resistance));
        assert_eq!(header.pole_width, Some(table.info().pole_width));
        assert_eq!(header.out_of_range, Some(table.info().out_of_range));
        let mut rows: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).skip(1).collect();
        let n = rows.len();
        rows = (0..n).map(|k| rows[(k * 37) % n]).collect();
        let mut text = String::from("% exported by some FE tool\npsi, F , theta,\"delta\"\n");
        for r in rows {
            let f: Vec<&str> = r.split(',').collect();
            text += &format!("{},{},{},{}\n", f[3], f[2], f[0], f[1]);
        }
        let info = from_json.info().clone();
        let from_csv = MagnetTable::from_csv_str(Path::new("t.csv"), &text, info.clone()).unwrap();
        assert_eq!(from_csv, from_json);
        // A spreadsheet's byte-order mark before the first line is not part of it.
        let bom = format!("\u{feff}{text}");
        assert_eq!(MagnetTable::from_csv_str(Path::new("t.csv"), &bom, info).unwrap(), from_json);
        let (a, b) = (from_json.model(), from_csv.model());
        for (t, d) in points(&table, 100) {
            assert_eq!(a.evaluate(input(t, d, 1e-3)), b.evaluate(input(t, d, 1e-3)));
        }
    }

    #[test]
    fn files_on_disk_and_csv_referenced_from_json() {
        let dir: PathBuf =
            std::env::temp_dir().join(format!("maglev-table-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let table = small_table(OutOfRangePolicy::Error);
        table.write_json(&dir.join("t.json")).unwrap();
        table.write_csv(&dir.join("grid.csv")).unwrap();
        std::fs::write(
            dir.join("ref.json"),
            r#"{"csv": "grid.csv", "turns": 600, "resistance": 6.5, "pole_width": 0.02,
                "out_of_range": "error", "description": "FE export"}"#,
        )
        .unwrap();
        let a = MagnetTable::read(&dir.join("t.json")).unwrap();
        let mut b = MagnetTable::read(&dir.join("ref.json")).unwrap();
        assert_eq!(b.info().description, "FE export");
        b.info.description = a.info().description.clone();
        assert_eq!(a, b);
        let e = MagnetTable::read(&dir.join("missing.json")).unwrap_err();
        assert!(e.to_string().contains("missing.json") && e.reason.contains("cannot read"), "{e}");
        std::fs::write(
            dir.join("bad-ref.json"),
            patched(r#"{"csv": "nope.csv", "theta": null, "delta": null, "F": null, "psi": null}"#),
        )
        .unwrap();
        let e = MagnetTable::read(&dir.join("bad-ref.json")).unwrap_err();
        assert!(e.file.ends_with("nope.csv"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn malformed_json_tables_are_reported_with_file_and_field() {
        assert!(MagnetTable::from_json_str(Path::new("magnet.json"), &patched("{}")).is_ok());
        let cases: [(&str, &str, &str); 13] = [
            (r#"{"out_of_range": null}"#, "out_of_range", "missing"),
            (r#"{"out_of_range": "wrap"}"#, "out_of_range", "expected one of: error, clamp"),
            (r#"{"theta": [0, 1, 1, 3]}"#, "theta[2]", "strictly increasing"),
            (r#"{"theta": [0, 2, 1, 3]}"#, "theta[2]", "strictly increasing"),
            (r#"{"theta": [0, 1, 2]}"#, "theta", "at least 4"),
            (r#"{"delta": [0, 1e-3, 2e-3, 3e-3]}"#, "delta[0]", "positive"),
            (
                r#"{"F": [[0, 1, 2, 3], [0, 1, 2, 3], [0, 1, 2], [0, 1, 2, 3]]}"#,
                "F[2]",
                "one per delta",
            ),
            (r#"{"F": [[0, 1, 2, 3], [0, 1, 2, 3], [0, 1, 2, 3]]}"#, "F", "one per theta"),
            (
                r#"{"psi": [[0, 1, 2, 3], [0, 1, "x", 3], [0, 1, 2, 3], [0, 1, 2, 3]]}"#,
                "psi[1][2]",
                "number",
            ),
            (r#"{"turns": 0}"#, "turns", "positive"),
            (r#"{"resitance": 1}"#, "resitance", "unknown field"),
            (r#"{"csv": "a.csv"}"#, "theta", "not both"),
            (r#"{"version": 2}"#, "version", "unsupported"),
        ];
        for (patch, field, reason) in cases {
            let e = json_err(&patched(patch));
            assert_eq!(e.field, field, "{patch}: {e}");
            assert!(e.reason.contains(reason), "{patch}: {e}");
            assert!(e.to_string().starts_with("magnet.json:1:"), "{e}");
            assert!(e.to_string().contains(&format!(": field `{field}`: ")), "{e}");
        }
        let e = json_err("{\"theta\": [1, 2,");
        assert!(e.to_string().starts_with("magnet.json:1:"), "{e}");
        assert!(e.reason.starts_with("not valid JSON"), "{e}");
    }

    /// A table read from a file had no limit on its nodes, and its spline (512 bytes a node)
    /// could take more memory than there is; it has that of a computed table.
    #[test]
    fn tables_of_more_than_a_million_nodes_are_refused() {
        let nd = 250_001;
        let delta: Vec<f64> = (1..=nd).map(|k| 1e-6 * k as f64).collect();
        let values = vec![0.0; 4 * nd];
        let e = MagnetTable::new(
            TableInfo::default(),
            vec![0.0, 1.0, 2.0, 3.0],
            delta,
            values.clone(),
            values,
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("theta: the grid has 4 theta x 250001 delta"), "{e}");
        assert!(e.contains("limit of 1000000"), "{e}");
    }

    /// Finite values whose spline overflows (one value near the largest double, or nodes
    /// 1e-300 apart) used to pass, and every evaluation gave NaN (a controller design that
    /// reported "a lift force of NaN N"); they are refused with the function they belong to.
    #[test]
    fn tables_whose_spline_overflows_are_refused() {
        let grid = |theta: Vec<f64>, f: f64, psi: f64| {
            let mut force: Vec<f64> = (0..16).map(|k| k as f64).collect();
            let mut flux: Vec<f64> = (0..16).map(|k| 0.01 * k as f64).collect();
            force[5] = f;
            flux[6] = psi;
            MagnetTable::new(TableInfo::default(), theta, vec![1e-3, 2e-3, 3e-3, 4e-3], force, flux)
        };
        let unit = vec![0.0, 1.0, 2.0, 3.0];
        assert!(grid(unit.clone(), 5.0, 0.06).is_ok());
        let e = grid(unit.clone(), 1e308, 0.06).unwrap_err().to_string();
        assert!(e.starts_with("F: ") && e.contains("beyond the range"), "{e}");
        let e = grid(unit.clone(), 5.0, -1e308).unwrap_err().to_string();
        assert!(e.starts_with("psi: "), "{e}");
        let e = grid(unit.iter().map(|x| x * 1e-300).collect(), 5.0, 0.06).unwrap_err().to_string();
        assert!(e.starts_with("F: "), "{e}");
    }

    /// A coil line given twice was taken in silence (the last one won), and a negative or
    /// zero value was reported without its line.
    #[test]
    fn csv_header_lines_given_twice_or_out_of_range_are_placed_at_their_line() {
        let parse = |text: &str| CsvTableHeader::parse(Path::new("g.csv"), text);
        let h = parse("# turns = 600\n# resistance = 0\ntheta,delta,F,psi\n").unwrap();
        assert_eq!((h.turns, h.resistance), (Some(600.0), Some(0.0)));
        // After a spreadsheet's byte-order mark too.
        assert_eq!(parse("\u{feff}# turns = 600\n").unwrap().turns, Some(600.0));
        let e = parse("# turns = 600\n# a comment = 1\n# turns = 500\n").unwrap_err();
        assert_eq!((e.field.as_str(), e.line), ("turns", Some(3)), "{e}");
        assert!(e.reason.contains("given twice (first on line 1)"), "{e}");
        for (text, reason) in [
            ("# turns = -1", "must be positive, found -1"),
            ("# turns = 0", "must be positive"),
            ("# resistance = -6.5", "must not be negative"),
            ("# pole_width = inf", "must be a finite number"),
            ("# turns = NaN", "must be a finite number"),
        ] {
            let e = parse(&format!("\n{text}\n")).unwrap_err();
            assert_eq!(e.line, Some(2), "{text}: {e}");
            assert!(e.reason.contains(reason), "{text}: {e}");
        }
    }

    #[test]
    fn quoted_csv_fields_are_read_as_their_contents() {
        let table = small_table(OutOfRangePolicy::Clamp);
        let info = table.info().clone();
        let plain = table.to_csv_string();
        // Every field quoted, blanks after some closing quotes and inside one pair of quotes
        // (trimmed away), comment lines with and without leading blanks.
        let mut quoted =
            String::from("# from a spreadsheet\n\"theta\",\"delta\" , \"F\",\" psi\"\n");
        for (k, row) in plain.lines().filter(|l| !l.starts_with('#')).skip(1).enumerate() {
            if k == 3 {
                quoted += "   % a comment\n";
            }
            let fields: Vec<String> = row.split(',').map(|f| format!("\"{f}\"")).collect();
            quoted += &fields.join("  ,");
            quoted += "\r\n";
        }
        let a = MagnetTable::from_csv_str(Path::new("plain.csv"), &plain, info.clone()).unwrap();
        let b = MagnetTable::from_csv_str(Path::new("quoted.csv"), &quoted, info).unwrap();
        assert_eq!(a, table);
        assert_eq!(b, table);
    }

    #[test]
    fn malformed_csv_grids_are_reported_with_file_line_and_column() {
        let good = "theta,delta,F,psi\n0,1e-3,1,0.1\n0,2e-3,2,0.2\n1,1e-3,3,0.3\n1,2e-3,4,0.4\n";
        // A valid 4 x 4 grid to mutate.
        let mut grid = String::from("theta,delta,F,psi\n");
        for i in 0..4 {
            for j in 0..4 {
                grid += &format!("{i},{}e-3,{},{}\n", j + 1, i * 4 + j, 0.1 * (i * 4 + j) as f64);
            }
        }
        assert!(MagnetTable::from_csv_str(Path::new("fe.csv"), &grid, TableInfo::default()).is_ok());
        let line = |k: usize, new: &str| {
            let mut l: Vec<&str> = grid.lines().collect();
            l[k - 1] = new;
            l.join("\n")
        };
        let drop = |k: usize| {
            let l: Vec<&str> = grid.lines().collect();
            l.iter()
                .enumerate()
                .filter(|(i, _)| i + 1 != k)
                .map(|(_, s)| *s)
                .collect::<Vec<_>>()
                .join("\n")
        };
        let cases: Vec<(String, &str, &str)> = vec![
            (line(7, "1,2e-3,5,nan"), "line 7, column psi", "not a finite number"),
            (line(7, "1,2e-3,abc,0.5"), "line 7, column F", "not a number"),
            // A quoted comma belongs to its field: four fields, the third not a number.
            (line(7, "1,2e-3,\"5,5\",0.5"), "line 7, column F", "not a number: \"5,5\""),
            (line(7, "1,2e-3,5,0.5,"), "line 7", "expected 4 values, found 5"),
            (line(7, "1,2e-3,5"), "line 7", "expected 4 values"),
            (line(1, "theta,delta,F,flux"), "line 1", "unknown column `flux`"),
            (line(1, "theta,delta,F"), "line 1", "lacks the column `psi`"),
            (line(7, "1,1e-3,5,0.5"), "line 7", "duplicate grid node"),
            (drop(7), "", "not a regular grid: no line for the node theta = 1, delta = 0.002"),
            (line(7, "1,2.5e-3,5,0.5"), "", "not a regular grid"),
            // Scattered values: 16 lines of 16 distinct theta and delta values each.
            (
                (0..16)
                    .map(|k| format!("{},{},1,0.1", k as f64, 1e-3 + 1e-4 * k as f64))
                    .fold("theta,delta,F,psi\n".to_string(), |t, l| t + &l + "\n"),
                "",
                "not a regular grid: 16 lines for 16 distinct theta x 16 distinct delta values",
            ),
            (good.to_string(), "", "at least 4"),
            (line(2, "0,-1e-3,0,0"), "line 2, column delta", "positive"),
            ("# only a comment\n".to_string(), "", "empty file"),
            // Skipped lines (comments, blanks) still count: grid line 7 is the file's 10th.
            (
                format!("% FE export\n\n  # theta in A\n{}", line(7, "1,2e-3,5,x")),
                "line 10, column psi",
                "not a number: \"x\"",
            ),
        ];
        for (text, field, reason) in cases {
            let e = csv_err(&text);
            assert_eq!(e.field, field, "{e}");
            assert!(e.reason.contains(reason), "{e}");
            assert!(e.to_string().starts_with("fe.csv: "), "{e}");
        }
    }

    /// The straightforward table magnet that the fast [`TableMagnet::evaluate`] replaced:
    /// separate coefficients of F and psi in local cell coordinates, binary-search look-up,
    /// derivatives scaled by 1/h afterwards.
    struct Reference {
        theta: Vec<f64>,
        delta: Vec<f64>,
        force: Vec<[f64; 16]>,
        psi: Vec<[f64; 16]>,
        pole_width: f64,
        policy: OutOfRangePolicy,
    }

    impl Reference {
        fn new(t: &MagnetTable) -> Reference {
            Reference {
                theta: t.theta.clone(),
                delta: t.delta.clone(),
                force: cell_coefficients(&t.theta, &t.delta, &t.force),
                psi: cell_coefficients(&t.theta, &t.delta, &t.flux_linkage),
                pole_width: t.info.pole_width,
                policy: t.info.out_of_range,
            }
        }

        fn evaluate(&self, input: MagnetInput) -> Result<MagnetOutput, OutOfRange> {
            let mut clamped = false;
            let mut limit = |input: &'static str, x: f64, min: f64, max: f64| {
                if x >= min && x <= max {
                    Ok(x)
                } else if x.is_nan() || self.policy == OutOfRangePolicy::Error {
                    Err(OutOfRange { input, value: x, min, max })
                } else {
                    clamped = true;
                    Ok(x.clamp(min, max))
                }
            };
            let (t, d, a) = (&self.theta, &self.delta, self.pole_width);
            let theta = limit("current_linkage", input.current_linkage, t[0], t[t.len() - 1])?;
            let delta = limit("air_gap", input.air_gap, d[0], d[d.len() - 1])?;
            let eps = limit("lateral_offset", input.lateral_offset, -a, a)?;
            let (f, f_t, f_d) = reference_eval(t, d, &self.force, theta, delta);
            let (p, p_t, p_d) = reference_eval(t, d, &self.psi, theta, delta);
            let c = -PI / (4.0 * a);
            Ok(MagnetOutput {
                lift_force: f,
                guidance_force: c * f * eps,
                flux_linkage: p,
                dforce_dcurrent_linkage: f_t,
                dforce_dair_gap: f_d,
                dforce_dlateral_offset: 0.0,
                dguidance_dcurrent_linkage: c * f_t * eps,
                dguidance_dair_gap: c * f_d * eps,
                dguidance_dlateral_offset: c * f,
                dflux_dcurrent_linkage: p_t,
                dflux_dair_gap: p_d,
                dflux_dlateral_offset: 0.0,
                clamped,
            })
        }
    }

    fn output_values(o: &MagnetOutput) -> [f64; 12] {
        [
            o.lift_force,
            o.guidance_force,
            o.flux_linkage,
            o.dforce_dcurrent_linkage,
            o.dforce_dair_gap,
            o.dforce_dlateral_offset,
            o.dguidance_dcurrent_linkage,
            o.dguidance_dair_gap,
            o.dguidance_dlateral_offset,
            o.dflux_dcurrent_linkage,
            o.dflux_dair_gap,
            o.dflux_dlateral_offset,
        ]
    }

    /// A non-uniform grid (O(1) look-up impossible) with smooth data.
    fn non_uniform_table() -> MagnetTable {
        let theta: Vec<f64> =
            (0..25).map(|i| -3000.0 + 8000.0 * (i as f64 / 24.0).powf(1.3)).collect();
        let delta: Vec<f64> = (0..20).map(|j| 0.5e-3 * 1.12f64.powi(j)).collect();
        let (mut force, mut psi) = (Vec::new(), Vec::new());
        for &t in &theta {
            for &d in &delta {
                let m = (t + 3300.0) / (d + 1e-3);
                force.push(1e-6 * m * m);
                psi.push(1e-4 * m / (1.0 + 1e-7 * m * m).sqrt());
            }
        }
        MagnetTable::new(TableInfo::default(), theta, delta, force, psi).unwrap()
    }

    /// Inputs for comparing evaluations on `table`'s grid: every node, points at and within a
    /// few ulps and 1e-12 of every node line and random ones (3000 per axis), points off the
    /// grid by little and by much, infinities and NaN; lateral offsets 0, +-a, beyond a, NaN
    /// and random ones in [-a, a].
    fn comparison_inputs(table: &MagnetTable, next: &mut impl FnMut() -> f64) -> Vec<MagnetInput> {
        let (t, d, a) = (table.theta(), table.delta(), table.info().pole_width);
        let ts = test_points(t, 3000, next);
        let ds = test_points(d, 3000, next);
        let mut pick = |v: &[f64]| v[(next() * v.len() as f64) as usize];
        let mut points: Vec<(f64, f64)> = Vec::new();
        points.extend(ts.iter().map(|&x| (x, pick(&ds))));
        points.extend(ds.iter().map(|&y| (pick(&ts), y)));
        points.extend(t.iter().flat_map(|&x| d.iter().map(move |&y| (x, y))));
        // Off the grid, by little and by much, and not numbers.
        let (t0, t1, d0, d1) = (t[0], t[t.len() - 1], d[0], d[d.len() - 1]);
        for x in [t0 - 1e-9, t0 - 800.0, t1 + 1e-9, t1 + 800.0, f64::NAN, f64::INFINITY] {
            points.extend([(x, pick(&ds)), (pick(&ts), 0.5 * (d0 + d1))]);
        }
        for y in [d0 - 1e-12, 0.0, -1e-3, d1 + 1e-12, d1 + 1e-3, f64::NAN, -f64::INFINITY] {
            points.extend([(pick(&ts), y), (t1 + 10.0, y)]);
        }
        let mut inputs: Vec<MagnetInput> = Vec::new();
        for (k, &(x, y)) in points.iter().enumerate() {
            let eps = match k % 16 {
                0 => 0.0,
                1 => a,
                2 => -a,
                3 => a * (1.0 + 1e-15 + next()),
                4 if k % 64 == 4 => f64::NAN,
                _ => a * (2.0 * next() - 1.0),
            };
            inputs.push(input(x, y, eps));
        }
        inputs
    }

    #[test]
    fn fast_evaluation_agrees_with_the_straightforward_one() {
        let mut next = uniform_numbers(0x5851_f42d_4c95_7f2d);
        for base in [default_table(), small_table(OutOfRangePolicy::Error), non_uniform_table()] {
            let (t, d) = (base.theta().to_vec(), base.delta().to_vec());
            let inputs = comparison_inputs(&base, &mut next);
            for policy in [OutOfRangePolicy::Error, OutOfRangePolicy::Clamp] {
                let mut table = base.clone();
                table.set_out_of_range(policy);
                let (fast, reference) = (table.model(), Reference::new(&table));
                let results: Vec<_> =
                    inputs.iter().map(|&x| (x, fast.evaluate(x), reference.evaluate(x))).collect();
                // Scale of each output over the table, for values near zero.
                let mut scale = [0.0f64; 12];
                for (_, _, r) in &results {
                    if let Ok(r) = r {
                        for (s, v) in scale.iter_mut().zip(output_values(r)) {
                            *s = s.max(v.abs());
                        }
                    }
                }
                let (mut inside, mut worst) = (0, 0.0f64);
                for (x, fast, reference) in &results {
                    match (fast, reference) {
                        (Ok(f), Ok(r)) => {
                            assert_eq!(f.clamped, r.clamped, "{x:?}");
                            inside += usize::from(!r.clamped);
                            let (fv, rv) = (output_values(f), output_values(r));
                            for q in 0..12 {
                                let size = rv[q].abs().max(1e-3 * scale[q]);
                                worst = worst.max((fv[q] - rv[q]).abs() / size);
                                assert!(
                                    (fv[q] - rv[q]).abs() <= 1e-12 * size,
                                    "output {q} at {x:?}: {:e} vs {:e}",
                                    fv[q],
                                    rv[q]
                                );
                            }
                        }
                        (Err(f), Err(r)) => {
                            assert_eq!((f.input, f.min, f.max), (r.input, r.min, r.max), "{x:?}");
                            assert!(f.value.to_bits() == r.value.to_bits(), "{x:?}");
                        }
                        _ => panic!("{x:?}: {fast:?} vs {reference:?}"),
                    }
                }
                assert!(inside > 4000, "{inside} points inside the grid");
                eprintln!(
                    "{} x {} grid, {policy:?}: {} inputs, largest relative difference {worst:.1e}",
                    t.len(),
                    d.len(),
                    inputs.len()
                );
            }
        }
    }

    /// The plant's fields of `evaluate` and `evaluate_for_plant` on batches of 4 inputs are
    /// the same bits; the same error and the index of the first input outside the range; the
    /// outputs before it written.
    #[test]
    fn plant_evaluation_is_evaluate_bit_for_bit() {
        let bits = |o: &PlantMagnetOutput| {
            let v = [
                o.lift_force,
                o.guidance_force,
                o.dflux_dcurrent_linkage,
                o.dflux_dair_gap,
                o.dflux_dlateral_offset,
            ];
            (v.map(f64::to_bits), o.clamped)
        };
        let mut next = uniform_numbers(0x1405_7b7e_f767_814f);
        for base in [default_table(), small_table(OutOfRangePolicy::Error), non_uniform_table()] {
            let mut inputs = comparison_inputs(&base, &mut next);
            // Mix the inputs off the grid (at the end of the list) into the batches.
            for k in (1..inputs.len()).rev() {
                inputs.swap(k, (next() * (k + 1) as f64) as usize);
            }
            for policy in [OutOfRangePolicy::Error, OutOfRangePolicy::Clamp] {
                let mut table = base.clone();
                table.set_out_of_range(policy);
                let model = table.model();
                let (mut compared, mut clamped, mut errors) = (0, 0, 0);
                for batch in inputs.chunks(4) {
                    let marker = PlantMagnetOutput { lift_force: -1.0, ..Default::default() };
                    let mut got = vec![marker; batch.len()];
                    let result = model.evaluate_for_plant(batch, &mut got);
                    let expected: Vec<_> = batch.iter().map(|&x| model.evaluate(x)).collect();
                    let first_bad = expected.iter().position(Result::is_err);
                    let good = first_bad.unwrap_or(batch.len());
                    for ((x, e), g) in batch.iter().zip(&expected).zip(&got).take(good) {
                        let e = PlantMagnetOutput::from(e.as_ref().unwrap());
                        assert_eq!(bits(g), bits(&e), "{x:?}: {g:?} vs {e:?}");
                        compared += 1;
                        clamped += usize::from(e.clamped);
                    }
                    match (result, first_bad) {
                        (Ok(()), None) => {}
                        (Err((i, e)), Some(j)) => {
                            assert_eq!(i, j, "{batch:?}");
                            let r = expected[j].as_ref().unwrap_err();
                            assert_eq!((e.input, e.min, e.max), (r.input, r.min, r.max));
                            assert_eq!(e.value.to_bits(), r.value.to_bits());
                            errors += 1;
                        }
                        (r, j) => panic!("{batch:?}: {r:?}, evaluate fails at {j:?}"),
                    }
                }
                eprintln!("{policy:?}: {compared} outputs ({clamped} clamped), {errors} errors");
                assert!(compared > 4000 && errors > 10, "{compared} {errors}");
                assert_eq!(clamped > 50, policy == OutOfRangePolicy::Clamp, "{clamped}");
            }
        }
        // The trait's default (from `evaluate`) for a model that does not override it.
        let em = crate::magnet::Electromagnet::default();
        let batch = [input(1000.0, 2e-3, 1e-3), input(-500.0, 3e-3, -2e-3), input(0.0, -1.0, 0.0)];
        let mut got = [PlantMagnetOutput::default(); 3];
        let e = em.evaluate_for_plant(&batch, &mut got).unwrap_err();
        assert_eq!((e.0, e.1), (2, em.evaluate(batch[2]).unwrap_err()));
        for (x, g) in batch.iter().zip(&got).take(2) {
            assert_eq!(*g, PlantMagnetOutput::from(&em.evaluate(*x).unwrap()));
        }
    }

    #[test]
    fn out_of_range_policies() {
        let table = small_table(OutOfRangePolicy::Error);
        let m = table.model();
        let ((t0, t1), (d0, d1)) = m.range();
        let e = m.evaluate(input(t1 + 1.0, 2e-3, 0.0)).unwrap_err();
        assert_eq!((e.input, e.min, e.max), ("current_linkage", t0, t1));
        assert_eq!(m.evaluate(input(0.0, d0 * 0.5, 0.0)).unwrap_err().input, "air_gap");
        assert_eq!(m.evaluate(input(0.0, 2e-3, 0.03)).unwrap_err().input, "lateral_offset");
        assert!(m.evaluate(input(f64::NAN, 2e-3, 0.0)).is_err());

        let c = small_table(OutOfRangePolicy::Clamp).model();
        let inside = c.evaluate(input(t1, d1, 0.0)).unwrap();
        let out = c.evaluate(input(t1 + 500.0, d1 + 1e-3, 0.0)).unwrap();
        assert!(!inside.clamped && out.clamped);
        assert_eq!(inside.lift_force, out.lift_force);
        assert_eq!(inside.dflux_dcurrent_linkage, out.dflux_dcurrent_linkage);
        assert!(out.dflux_dcurrent_linkage > 0.0, "the inductance stays that of the boundary");
        let e = c.evaluate(input(0.0, 2e-3, -0.05)).unwrap();
        assert!(e.clamped);
        assert_eq!(e.guidance_force, c.evaluate(input(0.0, 2e-3, -0.02)).unwrap().guidance_force);
        assert!(c.evaluate(input(f64::NAN, 2e-3, 0.0)).is_err(), "NaN is never clamped");
    }

    #[test]
    fn guidance_law() {
        let m = small_table(OutOfRangePolicy::Error).model();
        let o = m.evaluate(input(500.0, 2.5e-3, 3e-3)).unwrap();
        let k = PI * o.lift_force / (4.0 * 0.02);
        assert!((o.guidance_force + k * 3e-3).abs() < 1e-12 * k);
        assert_eq!(o.dguidance_dlateral_offset, -k);
        assert!(o.guidance_force < 0.0);
        let h = 1e-2;
        let d = (m.evaluate(input(500.0 + h, 2.5e-3, 3e-3)).unwrap().guidance_force
            - m.evaluate(input(500.0 - h, 2.5e-3, 3e-3)).unwrap().guidance_force)
            / (2.0 * h);
        assert!((d - o.dguidance_dcurrent_linkage).abs() < 1e-6 * d.abs());
    }

    #[test]
    fn grid_nodes() {
        let (t, d) = TableGrid::default().nodes().unwrap();
        assert_eq!((t.len(), d.len()), (101, 56));
        assert_eq!((t[0], t[100], d[0], d[20], d[55]), (-4000.0, 6000.0, 0.5e-3, 2.5e-3, 6.0e-3));
        let bad = TableGrid { theta_step: 300.0, ..TableGrid::default() };
        assert!(bad.nodes().unwrap_err().to_string().contains("multiple"));
        let doc = Document::parse(Path::new("g.json"), r#"{"delta_step": -1}"#).unwrap();
        let grid: TableGrid = doc.deserialize().unwrap();
        assert!(grid.check(&doc.top()).is_err());
        // Absurd sizes are refused before anything is allocated: one axis, or both together.
        let fine = TableGrid { delta_step: 1e-12, ..TableGrid::default() };
        assert!(fine
            .nodes()
            .unwrap_err()
            .to_string()
            .contains("more than a grid of at most 1000000"));
        let both = TableGrid { theta_step: 1.0, delta_step: 1e-7, ..TableGrid::default() };
        let e = both.nodes().unwrap_err().to_string();
        assert!(e.contains("10001 theta x 55001 delta") && e.contains("limit of 1000000"), "{e}");
    }
}
