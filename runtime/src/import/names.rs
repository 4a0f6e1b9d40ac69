//! Names of imported elements (docs/import.md): buses by their number in the source
//! file (`"7"`), branches `"FROM-TO"` and, where circuits between the same two buses are
//! parallel, `"FROM-TO#CKT"`; machines `"G<bus>"`, or `"G<bus>#<id>"` where a bus has
//! several generators.

use dfl_import::{Branch, Generator};

/// The name of bus `number`.
pub fn bus_name(number: i64) -> String {
    number.to_string()
}

/// A name per branch, in order: `"FROM-TO"`, or `"FROM-TO#CKT"` when another branch
/// joins the same two buses (either direction). A name still taken (a line and a
/// transformer with the same circuit id in PSS/E, which keeps them apart) gets the
/// transformer's `#T<CKT>`.
pub fn branch_names(branches: &[Branch]) -> Vec<String> {
    use std::collections::{HashMap, HashSet};
    let pair = |b: &Branch| (b.from.min(b.to), b.from.max(b.to));
    let mut per_pair: HashMap<(i64, i64), usize> = HashMap::with_capacity(branches.len());
    for b in branches {
        *per_pair.entry(pair(b)).or_default() += 1;
    }
    let mut names: Vec<String> = Vec::with_capacity(branches.len());
    let mut taken: HashSet<String> = HashSet::with_capacity(branches.len());
    for b in branches {
        let parallel = per_pair[&pair(b)] > 1;
        let mut name = if parallel {
            format!("{}-{}#{}", b.from, b.to, b.circuit)
        } else {
            format!("{}-{}", b.from, b.to)
        };
        if taken.contains(&name) && b.transformer {
            name = format!("{}-{}#T{}", b.from, b.to, b.circuit);
        }
        let base = name.clone();
        let mut k = 2;
        while taken.contains(&name) {
            name = format!("{base}~{k}");
            k += 1;
        }
        taken.insert(name.clone());
        names.push(name);
    }
    names
}

/// A name per generator, in order: `"G<bus>"`, or `"G<bus>#<id>"` where the bus has
/// several generators.
pub fn machine_names(generators: &[Generator]) -> Vec<String> {
    let mut per_bus: std::collections::HashMap<i64, usize> =
        std::collections::HashMap::with_capacity(generators.len());
    for g in generators {
        *per_bus.entry(g.bus).or_default() += 1;
    }
    generators
        .iter()
        .map(|g| {
            if per_bus[&g.bus] > 1 {
                format!("G{}#{}", g.bus, g.id)
            } else {
                format!("G{}", g.bus)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn branch(from: i64, to: i64, ckt: &str, transformer: bool) -> Branch {
        Branch {
            from,
            to,
            circuit: ckt.into(),
            r: 0.0,
            x: 0.1,
            b: 0.0,
            ratio: 1.0,
            angle_deg: 0.0,
            in_service: true,
            transformer,
            line: 1,
        }
    }

    #[test]
    fn parallel_circuits_get_their_circuit_id() {
        let b = [
            branch(5, 6, "1", false),
            branch(5, 6, "2", false),
            branch(6, 7, "1", false),
            branch(8, 7, "1", false),
            branch(7, 8, "2", false),
            branch(4, 9, "1", false),
            branch(4, 9, "1", true),
        ];
        assert_eq!(
            branch_names(&b),
            ["5-6#1", "5-6#2", "6-7", "8-7#1", "7-8#2", "4-9#1", "4-9#T1"]
        );
    }
}
