//! Place recognition without a vocabulary: multi-index hashing of binary descriptors.
//!
//! Each 256-bit descriptor is cut into sixteen 16-bit substrings; two descriptors closer than
//! 16 bits share at least one substring exactly (the pigeonhole argument of "Fast Search in
//! Hamming Space with Multi-Index Hashing", Norouzi, Punjani and Fleet, CVPR 2012), and nearer
//! ones share more. The index keeps, per substring position, the places each substring value
//! was seen in. A query's descriptors vote for the places that share their substrings, each
//! vote weighted by the substring's rarity, `ln(N / n)` for a value seen in `n` of `N` places
//! (the inverse document frequency of "Video Google", Sivic and Zisserman, ICCV 2003). The
//! substrings act as sixteen fixed vocabularies of 65 536 words that need no training, so the
//! index works on any data from its first place.

use monocle_features::Descriptor;

/// A place's number in its index: the order it was added in, from 0.
pub type PlaceId = u32;

/// Substrings per descriptor.
const CHUNKS: usize = 16;

/// A posting longer than this fraction of the places (and than [`MIN_SKIPPED_POSTING`]) is
/// skipped by a query: its weight is below ln 8 and walking it costs the most.
const SKIP_FRACTION: usize = 8;
/// The shortest posting ever skipped.
const MIN_SKIPPED_POSTING: usize = 16;
/// How many postings ahead a query reads the next one's first entry: the postings are far
/// apart in memory, and reading ahead lets the processor fetch several at once.
const READ_AHEAD: usize = 8;

/// The substring values per position: 16 bits.
const VALUES: usize = 1 << 16;
/// A (position, value) that no place holds yet.
const NO_POSTING: u32 = u32::MAX;

/// The places seen so far and their descriptors.
#[derive(Debug, Clone, Default)]
pub struct PlaceIndex {
    /// Per substring position and value (`position · 2¹⁶ + value`): its posting's slot in
    /// `postings`, or [`NO_POSTING`]. A table, not a hash map: 4 MB for every posting a run
    /// can have, and each lookup is one load at an address known in advance, so the
    /// processor overlaps many lookups' cache misses (where a hash map's probe waits on its
    /// bucket before it reaches the posting).
    slots: Vec<u32>,
    /// The places holding each (position, value) seen, ascending, each once.
    postings: Vec<Vec<PlaceId>>,
    /// Each place's descriptors, as added.
    descriptors: Vec<Vec<Descriptor>>,
    /// [`Self::add`]'s slots, kept for the next place.
    scratch: Vec<u32>,
}

/// A place a query resembles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaceMatch {
    /// The place.
    pub place: PlaceId,
    /// The share of the query's substring weight the place holds, in [0, 1]: 1 when every
    /// substring of the query is in the place.
    pub similarity: f32,
}

/// Reusable buffers of [`PlaceIndex::query`].
#[derive(Debug, Clone, Default)]
pub struct QueryWorkspace {
    scores: Vec<f32>,
    potential: f32,
}

impl QueryWorkspace {
    /// The last query's similarity to `place`, eligible or not (0 for an unknown place).
    pub fn similarity(&self, place: PlaceId) -> f32 {
        match self.scores.get(place as usize) {
            Some(&s) if self.potential > 0.0 => (s / self.potential).min(1.0),
            _ => 0.0,
        }
    }
}

impl PlaceIndex {
    /// An empty index.
    pub fn new() -> Self {
        Self {
            slots: vec![NO_POSTING; CHUNKS * VALUES],
            postings: Vec::new(),
            descriptors: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// The posting of substring `k`'s value `value`, if any place holds it.
    fn posting(&self, k: usize, value: u16) -> Option<&[PlaceId]> {
        match self.slots.get(k * VALUES + value as usize) {
            Some(&slot) if slot != NO_POSTING => Some(&self.postings[slot as usize]),
            _ => None,
        }
    }

    /// The number of places.
    pub fn len(&self) -> usize {
        self.descriptors.len()
    }

    /// Whether no place was added.
    pub fn is_empty(&self) -> bool {
        self.descriptors.is_empty()
    }

    /// Adds a place seen through `descriptors`; returns its id.
    pub fn add(&mut self, descriptors: &[Descriptor]) -> PlaceId {
        if self.slots.len() != CHUNKS * VALUES {
            self.slots = vec![NO_POSTING; CHUNKS * VALUES];
        }
        let id = self.descriptors.len() as PlaceId;
        // Every substring's slot first, then the appends in the same order: the slots'
        // addresses depend on nothing before them, so their cache misses overlap, and so do
        // the postings' once their slots are known.
        let mut slots = std::mem::take(&mut self.scratch);
        slots.clear();
        for d in descriptors {
            for k in 0..CHUNKS {
                let slot = &mut self.slots[k * VALUES + d.chunk(k) as usize];
                if *slot == NO_POSTING {
                    *slot = self.postings.len() as u32;
                    self.postings.push(Vec::new());
                }
                slots.push(*slot);
            }
        }
        for &slot in &slots {
            let list = &mut self.postings[slot as usize];
            if list.last() != Some(&id) {
                list.push(id);
            }
        }
        self.scratch = slots;
        self.descriptors.push(descriptors.to_vec());
        id
    }

    /// The descriptors `place` was added with (empty for an unknown place).
    pub fn descriptors(&self, place: PlaceId) -> &[Descriptor] {
        self.descriptors
            .get(place as usize)
            .map_or(&[][..], Vec::as_slice)
    }

    /// The places most like the one seen through `descriptors`, among those `eligible` accepts:
    /// at most `max_results` into `out`, by similarity (highest first, ties by id), none with
    /// a similarity of 0.
    pub fn query(
        &self,
        descriptors: &[Descriptor],
        eligible: impl Fn(PlaceId) -> bool,
        max_results: usize,
        ws: &mut QueryWorkspace,
        out: &mut Vec<PlaceMatch>,
    ) {
        out.clear();
        ws.scores.clear();
        ws.potential = 0.0;
        let n = self.len();
        if n == 0 {
            return;
        }
        ws.scores.resize(n, 0.0);
        let skip_above = (n / SKIP_FRACTION).max(MIN_SKIPPED_POSTING);
        // The weight a substring found in no place would have: the rarest word's.
        let unseen = ((n + 1) as f32).ln();
        // Each substring's posting first, then the votes in the same order: the lookups
        // depend on nothing before them, so the processor overlaps their cache misses, where
        // a vote's walk between two lookups would keep it waiting on each.
        let lists: Vec<Option<&[PlaceId]>> = descriptors
            .iter()
            .flat_map(|d| (0..CHUNKS).map(|k| self.posting(k, d.chunk(k))))
            .collect();
        let mut potential = 0.0f32;
        let mut ahead = 0u32;
        for (i, list) in lists.iter().enumerate() {
            if let Some(Some(next)) = lists.get(i + READ_AHEAD) {
                ahead ^= next.first().copied().unwrap_or(0);
            }
            match list {
                None => potential += unseen,
                Some(list) if list.len() > skip_above => {}
                Some(list) => {
                    let weight = (n as f32 / list.len() as f32).ln();
                    potential += weight;
                    for &p in *list {
                        ws.scores[p as usize] += weight;
                    }
                }
            }
        }
        std::hint::black_box(ahead);
        ws.potential = potential;
        if !(potential > 0.0) || max_results == 0 {
            return;
        }
        out.extend(
            ws.scores
                .iter()
                .enumerate()
                .filter(|&(p, &s)| s > 0.0 && eligible(p as PlaceId))
                .map(|(p, &s)| PlaceMatch {
                    place: p as PlaceId,
                    similarity: (s / potential).min(1.0),
                }),
        );
        out.sort_by(|a, b| {
            b.similarity
                .total_cmp(&a.similarity)
                .then(a.place.cmp(&b.place))
        });
        out.truncate(max_results);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Descriptors from a SplitMix64 stream.
    fn random(seed: u64, count: usize) -> Vec<Descriptor> {
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        (0..count)
            .map(|_| Descriptor([next(), next(), next(), next()]))
            .collect()
    }

    /// `d` with `flips` bits flipped, spread over the descriptor.
    fn flipped(d: &Descriptor, flips: usize, seed: u64) -> Descriptor {
        let mut out = *d;
        for i in 0..flips {
            let bit = ((i as u64 * 97 + seed * 31) % 256) as usize;
            out.0[bit / 64] ^= 1 << (bit % 64);
        }
        out
    }

    #[test]
    fn a_revisited_place_is_found_first_and_unrelated_ones_score_low() {
        let mut index = PlaceIndex::new();
        let places: Vec<_> = (0..50).map(|p| random(p, 200)).collect();
        for p in &places {
            index.add(p);
        }
        // Place 17 seen again, 20 of 256 bits changed in every descriptor, a third of them lost.
        let query: Vec<_> = places[17]
            .iter()
            .enumerate()
            .filter(|(i, _)| i % 3 != 0)
            .map(|(i, d)| flipped(d, 20, i as u64))
            .collect();
        let (mut ws, mut out) = (QueryWorkspace::default(), Vec::new());
        index.query(&query, |_| true, 5, &mut ws, &mut out);
        assert_eq!(out[0].place, 17, "{out:?}");
        assert!(out[0].similarity > 0.05, "{out:?}");
        assert!(out.len() == 1 || out[1].similarity < 0.2 * out[0].similarity);
        assert_eq!(ws.similarity(17), out[0].similarity);
        // Excluding it leaves only chance matches.
        index.query(&query, |p| p != 17, 5, &mut ws, &mut out);
        assert!(out.iter().all(|m| m.place != 17));
        assert!(out.first().is_none_or(|m| m.similarity < 0.01), "{out:?}");
    }

    #[test]
    fn an_empty_index_or_query_finds_nothing() {
        let (mut ws, mut out) = (QueryWorkspace::default(), Vec::new());
        let mut index = PlaceIndex::new();
        index.query(&random(1, 10), |_| true, 3, &mut ws, &mut out);
        assert!(out.is_empty());
        assert!(index.is_empty());
        index.add(&random(2, 10));
        index.query(&[], |_| true, 3, &mut ws, &mut out);
        assert!(out.is_empty());
        assert_eq!(index.descriptors(0).len(), 10);
        assert!(index.descriptors(9).is_empty());
    }

    proptest! {
        /// Any descriptors give sorted, bounded, eligible answers; the same query twice gives
        /// the same answer.
        #[test]
        fn answers_are_sorted_bounded_and_repeatable(
            seeds in proptest::collection::vec(0u64..1000, 1..8),
            query_seed in 0u64..1000,
            count in 0usize..40,
        ) {
            let mut index = PlaceIndex::new();
            for &s in &seeds {
                index.add(&random(s, count));
            }
            let q = random(query_seed, count);
            let (mut ws, mut a, mut b) = (QueryWorkspace::default(), Vec::new(), Vec::new());
            index.query(&q, |p| p % 2 == 0, 4, &mut ws, &mut a);
            index.query(&q, |p| p % 2 == 0, 4, &mut ws, &mut b);
            prop_assert_eq!(&a, &b);
            prop_assert!(a.len() <= 4);
            for m in &a {
                prop_assert!(m.place % 2 == 0);
                prop_assert!(m.similarity > 0.0 && m.similarity <= 1.0);
            }
            for w in a.windows(2) {
                prop_assert!(w[0].similarity >= w[1].similarity);
            }
        }
    }
}
