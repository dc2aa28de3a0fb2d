//! The BAL parser takes arbitrary bytes and arbitrary headers without panicking or
//! allocating for counts its input does not hold (a header of 10⁹ cameras would otherwise
//! reserve 96 GB and abort the test).

use monocle_optim::bal::parse_bal;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..4096)) {
        let _ = parse_bal("x.bal", &String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn arbitrary_headers_and_numbers(
        counts in prop::array::uniform3(prop_oneof![0u64..4, Just(1_000_000_000), Just(u64::MAX), Just(1 << 40)]),
        numbers in prop::collection::vec(prop_oneof![any::<f64>(), 0.0..3.0f64, Just(f64::NAN)], 0..200),
    ) {
        let text = format!(
            "{} {} {}\n{}",
            counts[0],
            counts[1],
            counts[2],
            numbers.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" ")
        );
        match parse_bal("x.bal", &text) {
            Ok(p) => {
                prop_assert_eq!(p.problem.cameras.len() as u64, counts[0]);
                prop_assert_eq!(p.problem.points.len() as u64, counts[1]);
            }
            Err(e) => prop_assert!(e.to_string().contains("x.bal"), "{}", e),
        }
    }
}
