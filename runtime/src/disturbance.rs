//! What disturbs the system in one run ([`Disturbance`]): a three-phase fault on a line
//! circuit (the seed's fault, sequence I or II), a three-phase fault at a bus, or a timed
//! event list (a case's `[[disturbances]]`), and the network stages each one makes.

use crate::case::{Case, Event, FaultScenario};
use crate::error::{Error, Result};
use crate::network::ScheduledStage;

/// The disturbance of one run.
#[derive(Clone, Debug, PartialEq)]
pub enum Disturbance {
    /// A three-phase fault at `lambda` along a line circuit at `t0`, cleared at `t1` by
    /// opening the circuit, which recloses at `t2` (sequence I) or stays open (II).
    LineFault(FaultScenario),
    /// A three-phase bus fault ([`BusFault`]).
    BusFault(BusFault),
    /// Timed switching events (a case's `[[disturbances]]` entry `name`); the times are
    /// fixed, so no clearing time can be searched.
    Events { name: String, events: Vec<Event> },
}

/// A three-phase bus fault at `t0_s` through `r_f + j x_f`, removed at `t1_s` together
/// with opening `open`, which are reclosed at `t2_s` when given.
#[derive(Clone, Debug, PartialEq)]
pub struct BusFault {
    /// Faulted bus.
    pub bus: String,
    /// Fault resistance, p.u.
    pub r_f: f64,
    /// Fault reactance, p.u.
    pub x_f: f64,
    /// Branches opened at `t1_s` (names as in [`Case::branch_refs`]).
    pub open: Vec<String>,
    /// Fault inception (s).
    pub t0_s: f64,
    /// Clearing (s).
    pub t1_s: f64,
    /// Reclosing of `open` (s); `None`: they stay open.
    pub t2_s: Option<f64>,
}

/// The times of a fault: inception, clearing, optional reclosing (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultTimes {
    pub t0_s: f64,
    pub t1_s: f64,
    pub t2_s: Option<f64>,
}

impl BusFault {
    /// The timed events of the fault.
    pub fn events(&self) -> Vec<Event> {
        let mut e = vec![
            Event::BusFault {
                t_s: self.t0_s,
                bus: self.bus.clone(),
                r_f_pu: self.r_f,
                x_f_pu: self.x_f,
            },
            Event::ClearFault { t_s: self.t1_s },
        ];
        if !self.open.is_empty() {
            e.push(Event::Open {
                t_s: self.t1_s,
                branches: self.open.clone(),
            });
            if let Some(t2) = self.t2_s {
                e.push(Event::Close {
                    t_s: t2,
                    branches: self.open.clone(),
                });
            }
        }
        e
    }
}

impl From<FaultScenario> for Disturbance {
    fn from(f: FaultScenario) -> Self {
        Disturbance::LineFault(f)
    }
}

impl From<BusFault> for Disturbance {
    fn from(b: BusFault) -> Self {
        Disturbance::BusFault(b)
    }
}

impl Disturbance {
    /// The fault's times; `None` for an event list.
    pub fn times(&self) -> Option<FaultTimes> {
        match self {
            Disturbance::LineFault(f) => Some(FaultTimes {
                t0_s: f.t0_s,
                t1_s: f.t1_s,
                t2_s: f.t2_s,
            }),
            Disturbance::BusFault(b) => Some(FaultTimes {
                t0_s: b.t0_s,
                t1_s: b.t1_s,
                t2_s: b.t2_s,
            }),
            Disturbance::Events { .. } => None,
        }
    }

    /// Set the fault's times; an event list has none to set (an error naming it).
    pub fn set_times(&mut self, t: FaultTimes) -> Result<()> {
        match self {
            Disturbance::LineFault(f) => {
                (f.t0_s, f.t1_s, f.t2_s) = (t.t0_s, t.t1_s, t.t2_s);
            }
            Disturbance::BusFault(b) => {
                (b.t0_s, b.t1_s, b.t2_s) = (t.t0_s, t.t1_s, t.t2_s);
            }
            Disturbance::Events { name, .. } => {
                return Err(Error::bad_input(format!(
                    "disturbance {name} is a list of timed events: its times are fixed"
                )));
            }
        }
        Ok(())
    }

    /// Set the clearing time `t1` (a CCT search varies it); an error for an event list.
    pub fn set_clearing_time(&mut self, t1: f64) -> Result<()> {
        let mut t = self.times().ok_or_else(|| {
            Error::bad_input(format!(
                "{}: a clearing time is searched on a line or bus fault, not on a list of timed events",
                self.describe()
            ))
        })?;
        t.t1_s = t1;
        self.set_times(t)
    }

    /// The line fault, when the disturbance is one.
    pub fn line_fault(&self) -> Option<&FaultScenario> {
        match self {
            Disturbance::LineFault(f) => Some(f),
            _ => None,
        }
    }

    /// The line fault, mutable, when the disturbance is one.
    pub fn line_fault_mut(&mut self) -> Option<&mut FaultScenario> {
        match self {
            Disturbance::LineFault(f) => Some(f),
            _ => None,
        }
    }

    /// The fault location `lambda` of a line fault.
    pub fn lambda(&self) -> Option<f64> {
        self.line_fault().map(|f| f.lambda)
    }

    /// The disturbance in a few words (`line fault on 7-5 circuit 1 at lambda = 0.005`,
    /// `bus fault at 16`, `disturbance trip`).
    pub fn describe(&self) -> String {
        match self {
            Disturbance::LineFault(f) => format!(
                "line fault on {} circuit {} at lambda = {}",
                f.line, f.circuit, f.lambda
            ),
            Disturbance::BusFault(b) => format!("bus fault at {}", b.bus),
            Disturbance::Events { name, .. } => format!("disturbance {name}"),
        }
    }

    /// The timed switching events of a bus fault or an event list; `None` for a line
    /// fault, whose stages come from [`crate::network::fault_schedule`].
    pub fn events(&self) -> Option<Vec<Event>> {
        match self {
            Disturbance::LineFault(_) => None,
            Disturbance::BusFault(b) => Some(b.events()),
            Disturbance::Events { events, .. } => Some(events.clone()),
        }
    }

    /// The network stages with their start times.
    pub fn schedule(&self, case: &Case) -> Result<Vec<ScheduledStage>> {
        match self {
            Disturbance::LineFault(f) => Ok(crate::network::fault_schedule(f)),
            _ => {
                let events = self.events().unwrap_or_default();
                crate::network::event_schedule(case, &events).map_err(|source| Error::Network {
                    context: "switching events".into(),
                    source,
                })
            }
        }
    }

    /// Everything the prepared networks depend on (all but the clearing time, which
    /// moves the stage boundaries only): sweeps share one preparation per key.
    pub fn preparation_key(&self) -> String {
        match self {
            Disturbance::LineFault(f) => format!(
                "line|{}|{}|{:?}|{:?}|{}",
                f.line,
                f.circuit,
                f.lambda.to_bits(),
                f.t0_s.to_bits(),
                f.t2_s.is_some()
            ),
            Disturbance::BusFault(b) => format!(
                "bus|{}|{:?}|{:?}|{:?}|{:?}|{}",
                b.bus,
                b.r_f.to_bits(),
                b.x_f.to_bits(),
                b.open,
                b.t0_s.to_bits(),
                b.t2_s.is_some()
            ),
            Disturbance::Events { name, events } => format!("events|{name}|{events:?}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bus() -> BusFault {
        BusFault {
            bus: "16".into(),
            r_f: 0.0,
            x_f: 1e-4,
            open: vec!["16-17".into()],
            t0_s: 0.1,
            t1_s: 0.2,
            t2_s: Some(0.5),
        }
    }

    #[test]
    fn bus_fault_events_clear_open_and_reclose() {
        let e = bus().events();
        assert_eq!(e.len(), 4);
        assert!(matches!(e[0], Event::BusFault { t_s, .. } if t_s == 0.1));
        assert!(matches!(e[1], Event::ClearFault { t_s } if t_s == 0.2));
        assert!(matches!(&e[2], Event::Open { t_s, .. } if *t_s == 0.2));
        assert!(matches!(&e[3], Event::Close { t_s, .. } if *t_s == 0.5));
        let mut b = bus();
        b.open.clear();
        assert_eq!(b.events().len(), 2, "nothing to open, nothing to reclose");
    }

    #[test]
    fn clearing_time_moves_only_t1_and_not_the_key() {
        let mut d = Disturbance::from(bus());
        let key = d.preparation_key();
        d.set_clearing_time(0.3).unwrap();
        assert_eq!(
            d.times(),
            Some(FaultTimes {
                t0_s: 0.1,
                t1_s: 0.3,
                t2_s: Some(0.5)
            })
        );
        assert_eq!(d.preparation_key(), key);
        let mut ev = Disturbance::Events {
            name: "trip".into(),
            events: Vec::new(),
        };
        let err = ev.set_clearing_time(0.3).unwrap_err().to_string();
        assert!(err.contains("disturbance trip"), "{err}");
        assert_eq!(ev.times(), None);
    }
}
