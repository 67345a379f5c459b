//! Every count template of the broad language states a count that the ranker's count
//! prior reads back, in both splits: a count the prior missed would train and test the
//! network on a cue it cannot see.

use groupjoin_ranker::count::stated_count;
use groupjoin_scene::Topology;
use groupjoin_sim::language::{Cue, GroupView};
use groupjoin_sim::phrasing::{Split, instruction, landmarks};
use rand::SeedableRng;

#[test]
fn every_count_template_is_read_back() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for split in [Split::InDistribution, Split::Shifted] {
        for t in Topology::ALL {
            let kind = landmarks(split, t)[0];
            for size in 2..=16 {
                let view = GroupView { topology: t, kind, size, bearing: 0.0, distance: 3.0 };
                for _ in 0..40 {
                    let text = instruction(&mut rng, split, &[view], Cue::Count);
                    assert_eq!(stated_count(&text), Some(size), "{split:?}: {text}");
                }
            }
        }
    }
}
