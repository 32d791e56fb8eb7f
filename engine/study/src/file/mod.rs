//! Study files: a declarative TOML description that expands into many cases.
//!
//! Expansion order (this is what `case_id` counts): the `[grid]` axes in file
//! order (the first varies slowest), then each `[[zip]]` group, then the
//! `[sample]` index (fastest). `case_id` is the index in that full product,
//! before `where` filters, so it is stable whatever is filtered or resumed.

mod criterion;
mod error;
mod expand;
mod expression;
mod listing;
mod load;
mod location;
mod report;
mod requirement;
mod robot;
mod sampling;
mod search;
mod search_table;

pub use criterion::{judge, CaseValues, Criterion, Outcome};
pub use error::{CaseError, StudyError};
pub use listing::{listing_cell, ListingError};
pub use load::{load, parse, parse_copy};
pub(crate) use report::report_schema;
pub use report::{resolve_column, ComparisonDecl, ComparisonRow, FigureDecl, PlotSpec, ReportDecl};
pub use requirement::{CellValue, Requirement, RequirementError};
pub(crate) use robot::{motors_schema, robot_schema};
pub use search::SupplyGrid;
pub(crate) use search_table::search_schema;
pub use search_table::Search;

use crate::params::{ParamSpec, Resolved, Settings, Value};

/// One swept parameter and its values.
#[derive(Clone, Debug)]
pub struct Axis {
    pub spec: &'static ParamSpec,
    pub values: Vec<Value>,
}

/// How sampled values are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleMethod {
    LatinHypercube,
    Random,
}

/// One sampled parameter: uniform in `[min, max]`, or log-uniform.
#[derive(Clone, Debug)]
pub struct SampledParam {
    pub spec: &'static ParamSpec,
    pub min: f64,
    pub max: f64,
    pub log: bool,
}

/// The `[sample]` table.
#[derive(Clone, Debug)]
pub struct Sample {
    pub method: SampleMethod,
    pub count: u64,
    pub params: Vec<SampledParam>,
    /// Latin-hypercube unit coordinates `[dim][index]` (empty for random).
    pub lhs: Vec<Vec<f64>>,
}

/// A `[derive]` entry: a parameter computed from others per case.
#[derive(Clone, Debug)]
pub struct Derived {
    pub spec: &'static ParamSpec,
    pub expression: String,
    pub tree: evalexpr::Node<evalexpr::DefaultNumericTypes>,
}

/// A `where` filter.
#[derive(Clone, Debug)]
pub struct Filter {
    pub expression: String,
    pub tree: evalexpr::Node<evalexpr::DefaultNumericTypes>,
}

/// A loaded, checked study.
#[derive(Clone, Debug)]
pub struct Study {
    pub name: String,
    pub description: String,
    pub seed: u64,
    pub max_cases: u64,
    pub base: crate::params::Settings,
    pub grid: Vec<Axis>,
    pub zips: Vec<Vec<Axis>>,
    pub sample: Option<Sample>,
    /// `[search]`: the cells' supply bisected instead of swept (never with
    /// `[sample]`).
    pub search: Option<Search>,
    pub derive: Vec<Derived>,
    pub filters: Vec<Filter>,
    /// What `armsweep report` draws (`[report]`), if the study declares it.
    pub report: Option<ReportDecl>,
    /// The study's own robot (`[robot]` + `[motors]`), used when `robot` is unset.
    pub robot: Option<crate::robots::RobotDef>,
    /// The file's text, and the study's identity for the manifest and
    /// every part: the FNV-1a 64 hash (hex) of its parsed content (comments
    /// and spacing do not count) and, when it reads input files, of their
    /// bytes ([`Study::inputs`]), so an edited URDF or catalogue is an
    /// edited study.
    pub text: String,
    pub hash: String,
    /// The input files the study reads (URDF arms, motor catalogues), each
    /// as (absolute path, FNV-1a 64 of the bytes this process read), in the
    /// order the study names them; empty for a results folder's copy.
    pub inputs: Vec<(String, String)>,
}

/// The default limit on a study's size (raise it with `[study] max_cases`).
pub const DEFAULT_MAX_CASES: u64 = 10_000_000;

pub use crate::input::fnv1a_hex;

impl Study {
    /// The most joints any case can have, asked of the robots the study
    /// resolves: its `[robot]` (used when `robot` is unset), every `robot`
    /// value in `[base]`, on an axis or in a zip, and the table's default
    /// robot when none is named. A `[derive]`d `robot` may be any built-in
    /// one. This is the width of the per-joint result columns.
    ///
    /// A URDF arm is read with each `robot.tip_link` the study gives (the
    /// chain, and so its joint count, depends on it). A URDF file that
    /// cannot be read counts as the most joints an arm may have: only a
    /// results folder's copy of a study can meet one (a study is checked
    /// when it loads to run), and its report then checks column names
    /// against the widest table.
    pub fn joint_count(&self) -> usize {
        use crate::robots::{builtin, BUILTIN_ROBOTS};
        let tips: Vec<Option<&str>> = {
            let mut t: Vec<Option<&str>> = self
                .base
                .get("robot.tip_link")
                .into_iter()
                .chain(
                    self.grid
                        .iter()
                        .chain(self.zips.iter().flatten())
                        .filter(|a| a.spec.name == "robot.tip_link")
                        .flat_map(|a| a.values.iter()),
                )
                .filter_map(|v| match v {
                    Value::Text(s) => Some(Some(s.as_str())),
                    _ => None,
                })
                .collect();
            if t.is_empty() {
                t.push(None);
            }
            t
        };
        let dof = |name: &str| {
            if crate::robots::is_urdf(name) {
                tips.iter()
                    .map(|tip| {
                        crate::robots::urdf_robot(std::path::Path::new(name), *tip)
                            .map_or(armsweep_core::dynamics::MAX_DOF, |r| r.dof())
                    })
                    .max()
                    .unwrap_or(0)
            } else {
                builtin(name).map_or(0, |r| r.dof())
            }
        };
        let mut named: Vec<String> = Vec::new();
        if let Some(Value::Text(r)) = self.base.get("robot") {
            named.push(r.clone());
        }
        for a in self.grid.iter().chain(self.zips.iter().flatten()) {
            if a.spec.name == "robot" {
                named.extend(a.values.iter().map(|v| v.to_string()));
            }
        }
        let mut n = named.iter().map(|r| dof(r)).max().unwrap_or(0);
        if self.derive.iter().any(|d| d.spec.name == "robot") {
            n = n.max(BUILTIN_ROBOTS.iter().map(|r| dof(r)).max().unwrap_or(0));
        }
        if named.is_empty() {
            n = n.max(match &self.robot {
                Some(def) => def.dof(),
                None => match crate::params::find("robot").map(|p| p.default) {
                    Some(crate::params::DefaultValue::Text(r)) => dof(r),
                    _ => 0,
                },
            });
        }
        n.max(1)
    }

    /// The URDF files the study's `robot` values name (in `[base]`, on axes
    /// and in zips), in order, each once, as absolute paths where they
    /// resolve.
    pub fn robot_files(&self) -> Vec<String> {
        self.files_named_by("robot", crate::robots::is_urdf)
    }

    /// What armsweep assumed for each URDF arm the study names (its
    /// [`crate::robots::RobotDef::assumptions`]: per joint where the default
    /// motor came from, and the tool point), by file as in
    /// [`Study::robot_files`], with `[base]`'s `robot.tip_link` if any. A
    /// case's own settings (catalogue motors, `motor.*`) are in its notes.
    pub fn robot_assumptions(&self) -> std::collections::BTreeMap<String, Vec<String>> {
        let tip_link = match self.base.get("robot.tip_link") {
            Some(crate::params::Value::Text(t)) => Some(t.as_str()),
            _ => None,
        };
        self.robot_files()
            .into_iter()
            .filter_map(|file| {
                let robot =
                    crate::robots::urdf_robot(std::path::Path::new(&file), tip_link).ok()?;
                Some((file, robot.assumptions()))
            })
            .collect()
    }

    /// The parameters the study sweeps, in file order: grid axes, zipped
    /// axes, sampled parameters, a search's supply (each once; `[derive]`d
    /// ones are not swept).
    pub fn swept_parameters(&self) -> Vec<&'static ParamSpec> {
        let mut out: Vec<&'static ParamSpec> = Vec::new();
        let specs = self
            .grid
            .iter()
            .chain(self.zips.iter().flatten())
            .map(|a| a.spec)
            .chain(
                self.sample
                    .iter()
                    .flat_map(|s| s.params.iter().map(|p| p.spec)),
            )
            .chain(self.search.iter().map(|s| s.supply));
        for spec in specs {
            if !out.iter().any(|o| o.name == spec.name) {
                out.push(spec);
            }
        }
        out
    }

    /// The layout of the study's results: per-joint columns for
    /// [`Study::joint_count`] joints, and the extra columns of the motor
    /// catalogues it names (those that can be read).
    pub fn results_layout(&self) -> crate::results::Results {
        let catalogs: Vec<_> = self
            .motor_catalogs()
            .iter()
            .filter_map(|p| crate::robots::catalog::cached(std::path::Path::new(p)).ok())
            .collect();
        crate::results::Results::with_catalog_columns(
            self.joint_count(),
            crate::results::CatalogColumn::of(catalogs.iter().map(|c| &**c)),
        )
    }

    /// The motor catalogues the study's `motor.catalog` values name, as
    /// [`Study::robot_files`] lists URDF files.
    pub fn motor_catalogs(&self) -> Vec<String> {
        self.files_named_by("motor.catalog", |_| true)
    }

    /// The values of parameter `name` that `is_file` takes for file paths
    /// (in `[base]`, on axes and in zips), in order, each once, as absolute
    /// paths where they resolve.
    fn files_named_by(&self, name: &str, is_file: impl Fn(&str) -> bool) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        let values = self.base.get(name).into_iter().chain(
            self.grid
                .iter()
                .chain(self.zips.iter().flatten())
                .filter(|a| a.spec.name == name)
                .flat_map(|a| a.values.iter()),
        );
        for v in values {
            if let Value::Text(p) = v {
                if is_file(p) {
                    // The absolute path when the file is there to resolve it.
                    let path = std::fs::canonicalize(p)
                        .map_or_else(|_| p.clone(), |c| c.to_string_lossy().into_owned());
                    if !out.contains(&path) {
                        out.push(path);
                    }
                }
            }
        }
        out
    }

    /// Resolves one case's settings against this study's robot.
    pub fn resolve(&self, settings: &Settings) -> Result<Resolved, crate::params::ParamError> {
        crate::params::resolve_with(settings, self.robot.as_ref())
    }
}
