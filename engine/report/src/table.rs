//! A results folder opened for answering questions: its columns, units and
//! study, and no rows. Every question streams the columns it needs
//! ([`ResultsTable::scan`]), so memory follows the answer (groups, cells,
//! lines), never the rows.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use armsweep_study::read::{Cell, ColumnKind, OwnedCell, ResultsFolder, Rows};

use crate::format::format_number;
use crate::ReportError;

/// A results folder to read: its columns and the study that wrote it.
#[derive(Clone, Debug)]
pub struct ResultsTable {
    pub folder: ResultsFolder,
    pub study_name: String,
    /// The `[report]` the study file declares (read from the study copy
    /// beside the results), if any.
    pub report: Option<armsweep_study::ReportDecl>,
    /// The study that wrote the folder (its copy beside the results), when
    /// it can be read: what it sweeps, and each case's settings.
    pub study: Option<armsweep_study::Study>,
    /// Set when the run that wrote the folder has not finished: what is
    /// missing and how to complete it.
    pub incomplete: Option<String>,
    /// Rows in the folder (from the parts' footers).
    pub rows: usize,
    /// Column names in file order.
    pub names: Vec<String>,
    /// `robot` labels that name the file too, per (robot, robot_file),
    /// where one name stands for several files (crate::robot_files).
    pub(crate) robot_labels: HashMap<(String, String), String>,
}

/// The columns one scan reads, by name, and where each is in its batches.
#[derive(Clone, Debug)]
pub struct Projection {
    names: Vec<String>,
    /// Each column's kind (`None`: no such column).
    kinds: Vec<Option<ColumnKind>>,
    /// `(robot, robot_file)` indices, when `robot` labels need the file.
    robot: Option<(usize, usize)>,
}

impl Projection {
    /// The columns of `wanted` (each once, in order), and `robot_file`
    /// where a `robot` label needs it.
    pub fn new<'a>(t: &ResultsTable, wanted: impl IntoIterator<Item = &'a str>) -> Self {
        let mut names: Vec<String> = Vec::new();
        for w in wanted {
            if !names.iter().any(|n| n == w) {
                names.push(w.to_string());
            }
        }
        let robot = names.iter().position(|n| n == "robot");
        let robot = match robot {
            Some(r) if !t.robot_labels.is_empty() => {
                let file = match names.iter().position(|n| n == armsweep_study::ROBOT_FILE) {
                    Some(f) => f,
                    None => {
                        names.push(armsweep_study::ROBOT_FILE.to_string());
                        names.len() - 1
                    }
                };
                Some((r, file))
            }
            _ => None,
        };
        let kinds = names.iter().map(|n| t.kind(n)).collect();
        Projection {
            names,
            kinds,
            robot,
        }
    }

    /// What the `c`-th column holds.
    pub fn kind(&self, c: usize) -> Option<ColumnKind> {
        self.kinds[c]
    }

    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Where column `name` is in the batches (it must be one asked for).
    pub fn index(&self, name: &str) -> usize {
        self.names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("column {name} is not in the projection"))
    }
}

/// A cell as a label: numbers as [`format_number`] writes them (integers
/// whole), a null number as `NaN`, null text as the empty string.
pub fn label(cell: Cell, kind: Option<ColumnKind>) -> String {
    match cell {
        Cell::Null if kind.is_some_and(ColumnKind::is_numeric) => "NaN".into(),
        Cell::Null => String::new(),
        Cell::Int(i) => i.to_string(),
        Cell::Num(x) => format_number(x),
        Cell::Text(s) => s.to_string(),
        Cell::Bool(b) => b.to_string(),
    }
}

/// Whether two cells of one column read the same as labels ([`label`]),
/// compared without formatting where the values are equal.
pub fn same_label(a: Cell, b: Cell, kind: Option<ColumnKind>) -> bool {
    match (a, b) {
        (Cell::Num(x), Cell::Num(y)) if x.to_bits() == y.to_bits() => true,
        (Cell::Num(x), Cell::Num(y)) => format_number(x) == format_number(y),
        (Cell::Text(x), Cell::Text(y)) => x == y,
        (Cell::Int(x), Cell::Int(y)) => x == y,
        (Cell::Bool(x), Cell::Bool(y)) => x == y,
        _ => label(a, kind) == label(b, kind),
    }
}

impl ResultsTable {
    /// Opens `dir` ([`ResultsFolder::open`]: every part listed and its
    /// identity checked); reads only the `robot` and `robot_file` columns,
    /// to tell arms that share a name apart.
    pub fn load(dir: &Path) -> Result<Self, ReportError> {
        let folder = ResultsFolder::open(dir)?;
        let mut t = ResultsTable {
            study_name: folder.study_name.clone(),
            report: folder.study.as_ref().and_then(|s| s.report.clone()),
            study: folder.study.clone(),
            incomplete: folder.incomplete.clone(),
            rows: folder.rows() as usize,
            names: folder.names(),
            robot_labels: HashMap::new(),
            folder,
        };
        t.robot_labels = t.robot_file_labels()?;
        Ok(t)
    }

    /// Streams the columns of `p` ([`ResultsFolder::scan`]).
    pub fn scan(
        &self,
        p: &Projection,
        fold: impl FnMut(&Rows) -> Result<(), ReportError>,
    ) -> Result<(), ReportError> {
        self.folder.scan(p.names(), fold)
    }

    /// What column `name` holds (`None`: no such column).
    pub fn kind(&self, name: &str) -> Option<ColumnKind> {
        self.folder.column(name).map(|c| c.kind)
    }

    /// Whether column `name` holds numbers.
    pub fn is_numeric(&self, name: &str) -> bool {
        self.kind(name).is_some_and(ColumnKind::is_numeric)
    }

    pub fn has(&self, name: &str) -> bool {
        self.folder.column(name).is_some()
    }

    /// Row `i` of column `c` of a batch read through `p` as a label: as
    /// [`label`], and a `robot` that shares its name with another file's
    /// arm named with its file.
    pub fn label(&self, p: &Projection, rows: &Rows, c: usize, i: usize) -> String {
        if let Some(relabelled) = self.relabelled(p, rows, c, i) {
            return relabelled.clone();
        }
        label(rows.get(c, i), p.kinds[c])
    }

    /// Row `i` of column `c` kept past its batch (a `robot` relabelled as
    /// [`ResultsTable::label`] says).
    pub fn owned(&self, p: &Projection, rows: &Rows, c: usize, i: usize) -> OwnedCell {
        match self.relabelled(p, rows, c, i) {
            Some(l) => OwnedCell::Text(l.clone()),
            None => rows.get(c, i).to_owned(),
        }
    }

    fn relabelled(&self, p: &Projection, rows: &Rows, c: usize, i: usize) -> Option<&String> {
        let (r, f) = p.robot.filter(|(r, _)| *r == c)?;
        if self.robot_labels.is_empty() {
            return None;
        }
        let robot = rows.text(r, i).unwrap_or_default();
        let file = rows.text(f, i).unwrap_or_default();
        self.robot_labels
            .get(&(robot.to_string(), file.to_string()))
    }

    /// The column a user's key names: a column name, or a parameter's dotted
    /// name (`motor.bandwidth` → `motor_bandwidth`, per-joint → `_j1`).
    pub fn resolve_key(&self, key: &str) -> Result<String, ReportError> {
        if let Some(c) = armsweep_study::resolve_column(key, &self.names) {
            return Ok(c.to_string());
        }
        let snake = key.replace('.', "_");
        let hint =
            armsweep_study::params::hint_among(&snake, self.names.iter().map(String::as_str));
        Err(ReportError::NoColumn {
            key: key.to_string(),
            hint,
        })
    }

    pub fn unit(&self, name: &str) -> &str {
        self.folder.unit(name)
    }

    /// The unit as the results store it (`-` for none).
    pub fn stored_unit(&self, name: &str) -> String {
        self.folder
            .column(name)
            .map_or_else(|| "-".into(), |c| c.unit.clone())
    }

    /// Every value of one column, in row order: for tests and small
    /// folders (a question streams instead).
    pub fn column_values(&self, name: &str) -> Result<Vec<OwnedCell>, ReportError> {
        let p = Projection::new(self, [name]);
        let c = p.index(name);
        let mut out = Vec::with_capacity(self.rows);
        self.scan(&p, |rows| {
            out.extend((0..rows.len()).map(|i| self.owned(&p, rows, c, i)));
            Ok(())
        })?;
        Ok(out)
    }

    /// [`Variation::varying_parameters`] from a scan of the parameter columns.
    pub fn varying_parameters(&self) -> Result<Vec<String>, ReportError> {
        let mut v = self.variation();
        let p = Projection::new(self, v.columns.iter().map(String::as_str));
        self.scan(&p, |rows| {
            v.observe(&p, rows);
            Ok(())
        })?;
        Ok(v.varying_parameters(self))
    }

    /// The parameter columns: those between `case_id` and the figures
    /// (`msqerr1`), in file order.
    pub(crate) fn parameter_columns(&self) -> &[String] {
        let end = self
            .names
            .iter()
            .position(|n| n == "msqerr1")
            .unwrap_or(self.names.len());
        &self.names[1.min(end)..end]
    }

    /// What to watch to know which parameters vary: every parameter column
    /// ([`Variation::varying_parameters`]) and, for the study's swept
    /// per-joint parameters, each joint's column against joint 1's
    /// ([`Variation::swept_columns`]).
    pub fn variation(&self) -> Variation {
        self.watch(true)
    }

    /// A [`Variation`] enough for [`Variation::swept_columns`] alone: the
    /// swept parameters' columns (every parameter column without a study
    /// copy).
    pub fn swept_variation(&self) -> Variation {
        self.watch(self.study.is_none())
    }

    fn watch(&self, every_parameter: bool) -> Variation {
        let mut columns: Vec<String> = if every_parameter {
            self.parameter_columns().to_vec()
        } else {
            Vec::new()
        };
        let mut pairs = Vec::new();
        if let Some(study) = &self.study {
            for spec in study.swept_parameters() {
                let stem = spec.column();
                if self.has(&stem) {
                    if !columns.contains(&stem) {
                        columns.push(stem);
                    }
                    continue;
                }
                let first = format!("{stem}_j1");
                if !self.has(&first) {
                    continue;
                }
                for j in 1.. {
                    let name = format!("{stem}_j{j}");
                    if !self.has(&name) {
                        break;
                    }
                    if !columns.contains(&name) {
                        columns.push(name.clone());
                    }
                    if j > 1 {
                        pairs.push((name, first.clone()));
                    }
                }
            }
        }
        Variation {
            kinds: columns.iter().map(|c| self.kind(c)).collect(),
            first: vec![None; columns.len()],
            varies: vec![false; columns.len()],
            differs: vec![false; pairs.len()],
            columns,
            pairs,
        }
    }
}

/// Which columns take more than one value (as labels), found while
/// streaming: [`Variation::observe`] each batch read through a projection
/// holding [`Variation::columns`].
#[derive(Clone, Debug)]
pub struct Variation {
    columns: Vec<String>,
    kinds: Vec<Option<ColumnKind>>,
    first: Vec<Option<OwnedCell>>,
    varies: Vec<bool>,
    /// (a joint's column, joint 1's): whether they differ in some row
    /// where the joint has a value.
    pairs: Vec<(String, String)>,
    differs: Vec<bool>,
}

impl Variation {
    /// The columns it reads.
    pub fn columns(&self) -> impl Iterator<Item = &str> {
        self.columns.iter().map(String::as_str)
    }

    pub fn observe(&mut self, p: &Projection, rows: &Rows) {
        for (k, name) in self.columns.iter().enumerate() {
            if self.varies[k] || rows.is_empty() {
                continue;
            }
            let c = p.index(name);
            let first = self.first[k].get_or_insert_with(|| rows.get(c, 0).to_owned());
            let kind = self.kinds[k];
            self.varies[k] =
                (0..rows.len()).any(|i| !same_label(rows.get(c, i), first.as_cell(), kind));
        }
        for (k, (joint, j1)) in self.pairs.iter().enumerate() {
            if self.differs[k] {
                continue;
            }
            let (a, b) = (p.index(joint), p.index(j1));
            let kind = self.kinds[self.columns.iter().position(|c| c == joint).unwrap_or(0)];
            self.differs[k] = (0..rows.len()).any(|i| {
                let x = rows.get(a, i);
                !same_label(x, rows.get(b, i), kind) && label(x, kind) != "NaN"
            });
        }
    }

    fn varies(&self, name: &str) -> bool {
        self.columns
            .iter()
            .position(|c| c == name)
            .is_some_and(|k| self.varies[k])
    }

    /// Parameter columns (between `case_id` and the figures) with more than
    /// one distinct value, in file order.
    pub fn varying_parameters(&self, t: &ResultsTable) -> Vec<String> {
        t.parameter_columns()
            .iter()
            .filter(|c| self.varies(c))
            .cloned()
            .collect()
    }

    /// The columns of the parameters the study sweeps (grid, zips,
    /// samples; never `[derive]`d ones), in the study's order, that take more
    /// than one value here: a per-joint parameter gives its `_j1` column, and
    /// its other joints' columns where they differ from joint 1 somewhere.
    /// Without a readable study copy, [`Variation::varying_parameters`].
    pub fn swept_columns(&self, t: &ResultsTable) -> Vec<String> {
        let Some(study) = &t.study else {
            return self.varying_parameters(t);
        };
        let mut out = Vec::new();
        for spec in study.swept_parameters() {
            let stem = spec.column();
            if t.has(&stem) {
                if self.varies(&stem) {
                    out.push(stem);
                }
                continue;
            }
            let first = format!("{stem}_j1");
            if !t.has(&first) {
                continue;
            }
            let mut joints = vec![first];
            for j in 2.. {
                let name = format!("{stem}_j{j}");
                if !t.has(&name) {
                    break;
                }
                let differs = self
                    .pairs
                    .iter()
                    .position(|(a, _)| *a == name)
                    .is_some_and(|k| self.differs[k]);
                if differs {
                    joints.push(name);
                }
            }
            if joints.iter().any(|n| self.varies(n)) {
                out.extend(joints);
            }
        }
        out
    }
}

/// The distinct labels of some columns, found while streaming.
#[derive(Clone, Debug, Default)]
pub struct Distinct {
    /// Per column, its distinct values (consecutive repeats skipped).
    values: Vec<Seen>,
}

/// One column's name, kind, distinct values and last value seen.
type Seen = (
    String,
    Option<ColumnKind>,
    HashSet<ValueKey>,
    Option<ValueKey>,
);

/// A cell as a hashable key (a float by its bits).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum ValueKey {
    Null,
    Int(i64),
    Num(u64),
    Text(String),
    Bool(bool),
}

impl ValueKey {
    fn same(&self, c: Cell) -> bool {
        match (self, c) {
            (ValueKey::Null, Cell::Null) => true,
            (ValueKey::Int(a), Cell::Int(b)) => *a == b,
            (ValueKey::Num(a), Cell::Num(b)) => *a == b.to_bits(),
            (ValueKey::Text(a), Cell::Text(b)) => a == b,
            (ValueKey::Bool(a), Cell::Bool(b)) => *a == b,
            _ => false,
        }
    }

    fn of(c: Cell) -> Self {
        match c {
            Cell::Null => ValueKey::Null,
            Cell::Int(i) => ValueKey::Int(i),
            Cell::Num(x) => ValueKey::Num(x.to_bits()),
            Cell::Text(s) => ValueKey::Text(s.to_string()),
            Cell::Bool(b) => ValueKey::Bool(b),
        }
    }

    fn label(&self, kind: Option<ColumnKind>) -> String {
        match self {
            ValueKey::Null => label(Cell::Null, kind),
            ValueKey::Int(i) => label(Cell::Int(*i), kind),
            ValueKey::Num(b) => label(Cell::Num(f64::from_bits(*b)), kind),
            ValueKey::Text(s) => s.clone(),
            ValueKey::Bool(b) => b.to_string(),
        }
    }
}

impl Distinct {
    pub fn new(t: &ResultsTable, columns: &[String]) -> Self {
        Distinct {
            values: columns
                .iter()
                .map(|c| (c.clone(), t.kind(c), HashSet::new(), None))
                .collect(),
        }
    }

    pub fn observe(&mut self, p: &Projection, rows: &Rows) {
        for (name, _, set, last) in &mut self.values {
            let c = p.index(name);
            for i in 0..rows.len() {
                let v = rows.get(c, i);
                if last.as_ref().is_some_and(|l| l.same(v)) {
                    continue;
                }
                let key = ValueKey::of(v);
                set.insert(key.clone());
                *last = Some(key);
            }
        }
    }

    /// How many distinct labels column `name` has.
    pub fn count(&self, name: &str) -> usize {
        self.values
            .iter()
            .find(|(n, ..)| n == name)
            .map_or(0, |(_, kind, set, _)| {
                set.iter()
                    .map(|v| v.label(*kind))
                    .collect::<HashSet<_>>()
                    .len()
            })
    }
}
