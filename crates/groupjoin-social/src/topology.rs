//! The three attention topologies of the paper's section "Problem Formulation".

/// The three attention topologies of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Topology {
    /// Sequential attention: a queue.
    Queue,
    /// Mutual attention: a conversation.
    Conversation,
    /// Directed shared attention: an audience.
    Audience,
}

impl Topology {
    /// All topologies, in a fixed order: the order of every per-topology vector
    /// (the ranker's topology probabilities, class indices in training).
    pub const ALL: [Topology; 3] = [Topology::Queue, Topology::Conversation, Topology::Audience];

    /// How many topologies there are: the width of a topology head.
    pub const COUNT: usize = Self::ALL.len();

    /// The lowercase name used in files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Queue => "queue",
            Self::Conversation => "conversation",
            Self::Audience => "audience",
        }
    }

    /// Its index in [`Topology::ALL`].
    pub fn index(&self) -> usize {
        match self {
            Self::Queue => 0,
            Self::Conversation => 1,
            Self::Audience => 2,
        }
    }
}

impl std::fmt::Display for Topology {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_is_the_position_in_all() {
        for (i, t) in Topology::ALL.iter().enumerate() {
            assert_eq!(t.index(), i);
        }
    }
}
