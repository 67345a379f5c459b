//! Behaviour of the hypothesis generator on hand-made formations and degenerate input.

use std::collections::HashSet;
use std::f64::consts::PI;

use groupjoin_geometry::{GeometryError, Person, PersonProblem, math::Point2};
use groupjoin_partition::{HypothesisParams, HypothesisSet, PartitionError, hypotheses};

fn at(id: u32, x: f64, y: f64) -> Person {
    Person::new(id, Point2::new(x, y), None)
}

fn facing(id: u32, x: f64, y: f64, yaw: f64) -> Person {
    Person::new(id, Point2::new(x, y), Some(yaw))
}

fn both_affinities() -> [HypothesisParams; 2] {
    [HypothesisParams::paper(), HypothesisParams::new()]
}

fn assert_well_formed(set: &HypothesisSet) {
    let mut seen = HashSet::new();
    for h in set {
        assert!(h.len() >= 2, "singleton {h:?}");
        assert!(h.windows(2).all(|w| w[0] < w[1]), "unsorted or repeated member in {h:?}");
        assert!(seen.insert(h.clone()), "duplicate {h:?}");
    }
}

#[test]
fn two_separated_clusters_are_split_exactly() {
    let mut people = Vec::new();
    for (c, (cx, cy)) in [(0.0, 0.0), (8.0, 1.0)].into_iter().enumerate() {
        for i in 0..4 {
            let a = i as f64 * PI / 2.0 + 0.3 * c as f64;
            people.push(facing((c * 4 + i) as u32, cx + 0.8 * a.cos(), cy + 0.8 * a.sin(), a + PI));
        }
    }
    for params in both_affinities() {
        let set = params.check().unwrap().generate(&people).unwrap();
        assert_well_formed(&set);
        assert!(set.contains(&[0, 1, 2, 3]) && set.contains(&[4, 5, 6, 7]), "{set:?}");
        // The whole scene comes first, then its first split: the cluster boundary.
        assert_eq!(set.as_slice()[0], vec![0, 1, 2, 3, 4, 5, 6, 7]);
        let first_split: HashSet<_> = set.as_slice()[1..3].iter().cloned().collect();
        assert_eq!(first_split, HashSet::from([vec![0, 1, 2, 3], vec![4, 5, 6, 7]]));
    }
}

#[test]
fn a_queue_with_one_doubled_gap_gives_the_whole_queue_and_both_halves() {
    // Seven people 0.8 m apart along x, facing the head at +x, with a 1.6 m gap after the
    // fourth; a chatting pair off to the side so that the queue is not the whole scene.
    let mut people: Vec<Person> = (0..7)
        .map(|i| {
            let x = -(i as f64) * 0.8 - if i >= 4 { 0.8 } else { 0.0 };
            facing(i, x, 0.0, 0.0)
        })
        .collect();
    people.push(facing(7, 3.0, 4.0, 0.0));
    people.push(facing(8, 3.7, 4.0, PI));
    for params in both_affinities() {
        let set = params.check().unwrap().generate(&people).unwrap();
        assert_well_formed(&set);
        assert!(set.contains(&[0, 1, 2, 3, 4, 5, 6]), "whole queue missing: {set:?}");
        assert!(set.contains(&[0, 1, 2, 3]), "front half missing: {set:?}");
        assert!(set.contains(&[4, 5, 6]), "back half missing: {set:?}");
    }
}

#[test]
fn orientation_separates_back_to_back_pairs() {
    // Two face-to-face pairs on a line, 1.0 m within each pair; the inner two stand back
    // to back only 0.8 m apart, so distance alone calls them the closest pair.
    let people = [facing(0, 0.0, 0.0, 0.0), facing(1, 1.0, 0.0, PI), facing(2, 1.8, 0.0, 0.0), facing(3, 2.8, 0.0, PI)];
    let first_split = |params: HypothesisParams| -> HashSet<Vec<u32>> {
        let set = params.check().unwrap().generate(&people).unwrap();
        set.as_slice()[1..3].iter().cloned().collect()
    };
    assert_eq!(first_split(HypothesisParams::new()), HashSet::from([vec![0, 1], vec![2, 3]]));

    // At one and the same distance: facing each other < side by side < back to back.
    let p = HypothesisParams::new().check().unwrap();
    let d = |a: f64, b: f64| p.effective_distance(&facing(0, 0.0, 0.0, a), &facing(1, 1.0, 0.0, b));
    let (face, side, back) = (d(0.0, PI), d(PI / 2.0, PI / 2.0), d(PI, 0.0));
    assert!(face < side && side < back, "{face} {side} {back}");
    assert!((side - 1.0).abs() < 1e-12, "side by side keeps the ground distance");
    assert_eq!(p.effective_distance(&at(0, 0.0, 0.0), &facing(1, 1.0, 0.0, PI)), 1.0, "unknown facing");
    let paper = HypothesisParams::paper().check().unwrap();
    assert_eq!(paper.effective_distance(&facing(0, 0.0, 0.0, PI), &facing(1, 1.0, 0.0, 0.0)), 1.0);
}

#[test]
fn degenerate_input_has_documented_results() {
    assert!(hypotheses(&[]).unwrap().is_empty());
    assert!(hypotheses(&[at(0, 1.0, 1.0)]).unwrap().is_empty());
    assert_eq!(hypotheses(&[at(0, 1.0, 1.0), at(1, 2.0, 1.0)]).unwrap().as_slice(), &[vec![0, 1]]);
    // Everyone at one spot: indistinguishable, so only the whole set.
    let same: Vec<Person> = (0..5).map(|i| at(i, 3.0, 3.0)).collect();
    assert_eq!(hypotheses(&same).unwrap().as_slice(), &[vec![0, 1, 2, 3, 4]]);
    // Coincident pairs among others, and a person far from everyone (zero degree).
    let mut people = vec![at(0, 0.0, 0.0), at(1, 0.0, 0.0), at(2, 0.5, 0.0), at(3, 0.5, 0.0), at(4, 0.3, 0.4)];
    people.push(at(5, 1.0e4, 0.0));
    people.extend((0..3).map(|i| at(6 + i, 5.0 + i as f64 * 0.6, 0.0)));
    for params in both_affinities() {
        let set = params.check().unwrap().generate(&people).unwrap();
        assert_well_formed(&set);
        assert!(set.contains(&[0, 1, 2, 3, 4]), "{set:?}");
        assert!(set.iter().all(|h| !h.contains(&5) || h.len() == people.len()), "the far person joined a group");
    }
}

#[test]
fn bad_input_is_an_error() {
    let nan = [at(0, 0.0, 0.0), at(1, f64::NAN, 0.0)];
    let problem = |people: &[Person]| match hypotheses(people) {
        Err(PartitionError::People(GeometryError::Person { index, id, problem })) => (index, id, problem),
        other => panic!("expected a person error, got {other:?}"),
    };
    assert_eq!(problem(&nan), (1, 1, PersonProblem::NotFinite { field: "position" }));
    let inf_yaw = [at(0, 0.0, 0.0), Person { yaw: Some(f64::INFINITY), ..at(1, 1.0, 0.0) }];
    assert_eq!(problem(&inf_yaw), (1, 1, PersonProblem::NotFinite { field: "yaw" }));
    let dup = [at(3, 0.0, 0.0), at(3, 1.0, 0.0)];
    assert_eq!(problem(&dup), (1, 3, PersonProblem::DuplicateId { first: 0 }));
    let far = [at(0, 0.0, 0.0), at(1, 1e300, 0.0)];
    assert_eq!(problem(&far), (1, 1, PersonProblem::OutOfRange { value: 1e300 }));
}

#[test]
fn generation_is_deterministic_and_scale_free() {
    // A pseudo-random crowd (fixed LCG so the test needs no RNG crate).
    let mut state = 12345u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let people: Vec<Person> =
        (0..25).map(|i| facing(i, next() * 10.0, next() * 10.0, next() * std::f64::consts::TAU)).collect();
    let a = hypotheses(&people).unwrap();
    let b = hypotheses(&people).unwrap();
    assert_eq!(a, b);
    assert_well_formed(&a);
    // Centimetres instead of metres: the self-tuning affinity does not care.
    let cm: Vec<Person> = people.iter().map(|p| Person { position: p.position * 100.0, ..*p }).collect();
    assert_eq!(hypotheses(&cm).unwrap(), a);
}
