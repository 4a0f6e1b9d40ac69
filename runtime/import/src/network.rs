//! The neutral network data both formats are read into: MATPOWER's quantities (MW, MVAr,
//! p.u. on the system base, degrees), with the source file's numbering and line of each
//! record kept so that later steps can name them.

/// Which format and version a [`Network`] was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceFormat {
    /// MATPOWER case file, `mpc.version = '2'`.
    Matpower,
    /// PSS/E RAW with its revision (32, 33 or 34).
    PsseRaw { version: u32 },
}

/// Bus type as in MATPOWER (`1` PQ, `2` PV, `3` slack/reference, `4` isolated); PSS/E's
/// `IDE` uses the same codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BusType {
    Pq,
    Pv,
    Slack,
    Isolated,
}

impl BusType {
    pub fn from_code(code: i64) -> Option<BusType> {
        match code {
            1 => Some(BusType::Pq),
            2 => Some(BusType::Pv),
            3 => Some(BusType::Slack),
            4 => Some(BusType::Isolated),
            _ => None,
        }
    }

    pub fn code(self) -> i64 {
        match self {
            BusType::Pq => 1,
            BusType::Pv => 2,
            BusType::Slack => 3,
            BusType::Isolated => 4,
        }
    }
}

/// A bus with its load and shunt totals (PSS/E load and fixed-shunt records are summed
/// onto their bus, in service only, as MATPOWER stores them).
#[derive(Debug, Clone, PartialEq)]
pub struct Bus {
    /// The bus number in the source file.
    pub number: i64,
    /// PSS/E's name (trimmed); empty for MATPOWER.
    pub name: String,
    pub kind: BusType,
    /// Constant-power load, MW and MVAr.
    pub pd_mw: f64,
    pub qd_mvar: f64,
    /// Shunt conductance and susceptance, MW and MVAr consumed/injected at 1 p.u. voltage
    /// (`bs > 0` is a capacitor).
    pub gs_mw: f64,
    pub bs_mvar: f64,
    /// Voltage magnitude (p.u.) and angle (degrees): the file's solution or start point.
    pub vm_pu: f64,
    pub va_deg: f64,
    pub base_kv: f64,
    /// 1-based line of the record.
    pub line: usize,
}

/// A generator (MATPOWER `gen` row, PSS/E generator record).
#[derive(Debug, Clone, PartialEq)]
pub struct Generator {
    pub bus: i64,
    /// PSS/E's machine id (trimmed); for MATPOWER, "1", "2", ... per bus in file order.
    pub id: String,
    pub pg_mw: f64,
    pub qg_mvar: f64,
    pub qmax_mvar: f64,
    pub qmin_mvar: f64,
    /// Voltage set point, p.u.
    pub vg_pu: f64,
    /// Machine MVA base.
    pub mbase_mva: f64,
    pub in_service: bool,
    /// PSS/E `ZSORCE` (`ZR`, `ZX`), p.u. on `mbase_mva`; `None` for MATPOWER.
    pub zsource: Option<(f64, f64)>,
    pub pmax_mw: f64,
    pub pmin_mw: f64,
    /// The unit's fuel as the file names it (MATPOWER `mpc.genfuel`: `coal`, `ng`,
    /// `nuclear`, `hydro`, `wind`, `solar`, ...); `None` when the file has none.
    pub fuel: Option<String>,
    pub line: usize,
}

/// A branch in MATPOWER's pi model: series `r + jx` and total charging `b` (p.u. on the
/// system base), an ideal transformer of ratio `ratio` and shift `angle_deg` at the from
/// end (`ratio = 1` for a line).
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    pub from: i64,
    pub to: i64,
    /// PSS/E's circuit id (trimmed); for MATPOWER, "1", "2", ... per bus pair in file order.
    pub circuit: String,
    pub r: f64,
    pub x: f64,
    pub b: f64,
    pub ratio: f64,
    pub angle_deg: f64,
    pub in_service: bool,
    /// A transformer (MATPOWER: `ratio != 0` or `angle != 0`; PSS/E: a transformer record).
    pub transformer: bool,
    pub line: usize,
}

/// A PSS/E two-winding transformer as written (the fields the import uses), before its
/// conversion to a [`Branch`].
#[derive(Debug, Clone, PartialEq)]
pub struct Transformer2W {
    pub from: i64,
    pub to: i64,
    pub circuit: String,
    /// Winding data code: 1 p.u. of bus base voltage, 2 kV, 3 p.u. of `nomv`.
    pub cw: i64,
    /// Impedance code: 1 p.u. on system base, 2 p.u. on winding base, 3 load loss (W) and |Z|.
    pub cz: i64,
    /// Magnetizing admittance code: 1 p.u. on system base, 2 no-load loss (W) and I0.
    pub cm: i64,
    pub mag1: f64,
    pub mag2: f64,
    pub r12: f64,
    pub x12: f64,
    pub sbase12: f64,
    pub windv1: f64,
    pub nomv1: f64,
    pub ang1_deg: f64,
    pub windv2: f64,
    pub nomv2: f64,
    pub in_service: bool,
    pub line: usize,
}

/// A parsed network: buses, generators, branches (lines and, for PSS/E, the two-winding
/// transformers converted to branches), base MVA and, where the file has it, frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    pub file: String,
    pub format: SourceFormat,
    pub base_mva: f64,
    /// PSS/E `BASFRQ`; `None` for MATPOWER (which has no frequency).
    pub base_frequency_hz: Option<f64>,
    /// The case title (PSS/E's two heading lines, MATPOWER's function name).
    pub title: String,
    pub buses: Vec<Bus>,
    pub generators: Vec<Generator>,
    pub branches: Vec<Branch>,
    /// The PSS/E transformer records as written (also in `branches`, converted).
    pub transformers: Vec<Transformer2W>,
    pub warnings: Vec<crate::Warning>,
}

impl Network {
    pub fn bus(&self, number: i64) -> Option<&Bus> {
        self.buses.iter().find(|b| b.number == number)
    }
}
