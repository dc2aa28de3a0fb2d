//! Which files are frames, and their order: image extensions and natural order of names.

use std::path::Path;

/// The extensions of the image files read as frames (any case): every format the `image`
/// crate is built with here.
pub const FRAME_EXTENSIONS: [&str; 10] = [
    "png", "jpg", "jpeg", "pgm", "ppm", "pnm", "pbm", "bmp", "tif", "tiff",
];

/// The lowercase extension of a path.
pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// The number of digits of the last run of digits in a file name's stem.
pub(crate) fn last_number_width(name: &str) -> Option<usize> {
    let stem = name.rsplit_once('.').map_or(name, |(s, _)| s);
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    Some(end - start)
}

/// Natural order of names: runs of digits compare as numbers, everything else as text, so
/// that `img_2.png` comes before `img_10.png`. Equal numbers written with different widths
/// (`7` and `007`) differ only where nothing else does: the shorter first, so the order is
/// total.
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    let mut width_tie = Ordering::Equal;
    while i < a.len() && j < b.len() {
        if a[i].is_ascii_digit() && b[j].is_ascii_digit() {
            let run =
                |s: &[u8], k: usize| k + s[k..].iter().take_while(|c| c.is_ascii_digit()).count();
            let (ei, ej) = (run(a, i), run(b, j));
            let strip = |s: &[u8]| {
                let z = s.iter().take_while(|&&c| c == b'0').count();
                s[z..].to_vec()
            };
            let (na, nb) = (strip(&a[i..ei]), strip(&b[j..ej]));
            let by_value = na.len().cmp(&nb.len()).then_with(|| na.cmp(&nb));
            if by_value != Ordering::Equal {
                return by_value;
            }
            width_tie = width_tie.then((ei - i).cmp(&(ej - j)));
            (i, j) = (ei, ej);
        } else {
            match a[i].cmp(&b[j]) {
                Ordering::Equal => {}
                o => return o,
            }
            i += 1;
            j += 1;
        }
    }
    (a.len() - i).cmp(&(b.len() - j)).then(width_tie)
}

#[cfg(test)]
mod order_is_total {
    use std::cmp::Ordering;

    use proptest::prelude::*;

    use super::natural_cmp;

    fn name() -> impl Strategy<Value = String> {
        "[a0-9_.]{0,8}"
    }

    proptest! {
        // A sort needs a total order: equal only for equal names, antisymmetric, transitive.
        #[test]
        fn natural_order_is_a_total_order(a in name(), b in name(), c in name()) {
            let ab = natural_cmp(&a, &b);
            prop_assert_eq!(ab == Ordering::Equal, a == b);
            prop_assert_eq!(ab, natural_cmp(&b, &a).reverse());
            if ab != Ordering::Greater && natural_cmp(&b, &c) != Ordering::Greater {
                prop_assert_ne!(natural_cmp(&a, &c), Ordering::Greater);
            }
        }
    }
}
