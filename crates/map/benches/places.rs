//! Retrieval over a place index the size of a 2 000-frame drive's: 600 places of 600
//! descriptors each, drawn from a shared pool of 20 000 with a few bits flipped (a scene's
//! corners repeat across its places, which makes the postings long, as on real drives). The
//! query is a place seen again. Times `PlaceIndex::query` and `PlaceIndex::add`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use monocle_features::Descriptor;
use monocle_map::{PlaceIndex, QueryWorkspace};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const PLACES: usize = 600;
const PER_PLACE: usize = 600;
const POOL: usize = 20_000;

fn descriptor(rng: &mut ChaCha8Rng) -> Descriptor {
    Descriptor([rng.random(), rng.random(), rng.random(), rng.random()])
}

/// `d` with `flips` random bits flipped.
fn noisy(d: &Descriptor, flips: usize, rng: &mut ChaCha8Rng) -> Descriptor {
    let mut out = *d;
    for _ in 0..flips {
        let bit = rng.random_range(0..256usize);
        out.0[bit / 64] ^= 1 << (bit % 64);
    }
    out
}

fn benches(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let pool: Vec<Descriptor> = (0..POOL).map(|_| descriptor(&mut rng)).collect();
    let places: Vec<Vec<Descriptor>> = (0..PLACES)
        .map(|_| {
            (0..PER_PLACE)
                .map(|_| noisy(&pool[rng.random_range(0..POOL)], 4, &mut rng))
                .collect()
        })
        .collect();
    let mut index = PlaceIndex::new();
    for p in &places {
        index.add(p);
    }
    let query: Vec<Descriptor> = places[PLACES / 3]
        .iter()
        .map(|d| noisy(d, 8, &mut rng))
        .collect();
    let (mut ws, mut out) = (QueryWorkspace::default(), Vec::new());
    c.bench_function("place_query_600x600", |b| {
        b.iter(|| {
            index.query(black_box(&query), |_| true, 3, &mut ws, &mut out);
            black_box(out.len())
        })
    });
    // Adding a place to the index, which grows from 600 places on.
    let mut grown = index.clone();
    let mut next = 0;
    c.bench_function("place_add_to_600", |b| {
        b.iter(|| {
            next = (next + 1) % PLACES;
            black_box(grown.add(&places[next]))
        })
    });
}

criterion_group!(places, benches);
criterion_main!(places);
