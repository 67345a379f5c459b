//! Embeddings of short texts that recur (landmark labels), computed once. Landmarks are
//! static, so after a scene's first query only the instruction needs the encoder (8 ms
//! instead of 24 ms with four labels).

use std::collections::HashMap;
use std::sync::Mutex;

use crate::{Result, TextEncoder, TextEncoding};

/// How many labels a cache holds by default before it starts over.
pub const DEFAULT_CAPACITY: usize = 4096;

/// A thread-safe cache of sentence embeddings, bounded: when full it is emptied, so that
/// a robot that drives through a city of labels keeps bounded memory.
#[derive(Debug)]
pub struct EmbeddingCache {
    map: Mutex<HashMap<String, Vec<f32>>>,
    capacity: usize,
}

impl Default for EmbeddingCache {
    fn default() -> Self {
        Self::with_capacity(DEFAULT_CAPACITY)
    }
}

impl EmbeddingCache {
    /// An empty cache holding at most `capacity` texts (at least one).
    pub fn with_capacity(capacity: usize) -> Self {
        Self { map: Mutex::default(), capacity: capacity.max(1) }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Vec<f32>>> {
        self.map.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Number of texts held.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The embeddings of `labels` from `fresh` or the cache; `fresh` is stored.
    fn merge(&self, labels: &[&str], fresh: HashMap<&str, Vec<f32>>) -> Vec<Vec<f32>> {
        let mut cache = self.lock();
        let out = labels.iter().map(|l| fresh.get(l).or_else(|| cache.get(*l)).cloned().unwrap_or_default()).collect();
        if cache.len() + fresh.len() > self.capacity {
            cache.clear();
        }
        for (l, e) in fresh {
            cache.insert(l.to_owned(), e);
        }
        out
    }

    /// Encodes `text` fully (its token states are needed, so it is never cached) and
    /// returns the embeddings of `labels`, in order, in one encoder pass for the text and
    /// every label not seen before. The lock is not held while encoding, so threads
    /// sharing a cache wait on each other only for the look-ups.
    ///
    /// # Errors
    /// [`crate::TextError::Empty`] for a blank text or label, and the encoder's own.
    pub fn encode_with_labels(
        &self,
        encoder: &TextEncoder,
        text: &str,
        labels: &[&str],
    ) -> Result<(TextEncoding, Vec<Vec<f32>>)> {
        let mut batch: Vec<&str> = vec![text];
        {
            let cache = self.lock();
            for l in labels {
                if !cache.contains_key(*l) && !batch[1..].contains(l) {
                    batch.push(l);
                }
            }
        }
        let mut encoded = encoder.encode_batch(&batch)?.into_iter();
        let first = encoded.next().expect("one output per input");
        let fresh: HashMap<&str, Vec<f32>> = batch[1..].iter().copied().zip(encoded.map(|e| e.embedding)).collect();
        Ok((first, self.merge(labels, fresh)))
    }

    /// The embeddings of `labels`, in order, encoding only those not seen before.
    ///
    /// # Errors
    /// As [`EmbeddingCache::encode_with_labels`].
    pub fn embed_all(&self, encoder: &TextEncoder, labels: &[&str]) -> Result<Vec<Vec<f32>>> {
        let mut out = Vec::with_capacity(labels.len());
        // Chunks keep one padded batch small when many labels are new.
        for chunk in labels.chunks(64) {
            let missing: Vec<&str> = {
                let cache = self.lock();
                let mut m: Vec<&str> = chunk.iter().copied().filter(|l| !cache.contains_key(*l)).collect();
                m.sort_unstable();
                m.dedup();
                m
            };
            let fresh: HashMap<&str, Vec<f32>> = if missing.is_empty() {
                HashMap::new()
            } else {
                missing.iter().copied().zip(encoder.encode_batch(&missing)?.into_iter().map(|e| e.embedding)).collect()
            };
            out.extend(self.merge(chunk, fresh));
        }
        Ok(out)
    }
}
