//! The S-bend: a short S-shaped 6 mm lumen in an 80 mm × 50 mm image at 0.1 mm/px, fast
//! enough to plan in a test or an example. Drawn on demand, not shipped in `phantoms/`.
//!
//! ```
//! let img = magplan::phantom::s_bend::phantom().render();
//! assert_eq!(img.dimensions(), (800, 500));
//! ```

use super::synthetic::{Piece, SyntheticPhantom, Tube};

/// The S-bend's centerline: in from the left border, 18 mm straight, a 35° bend left and
/// one right (both of 20 mm radius) 8 mm apart, then 45 mm straight out through the right
/// border; half-width 3 mm.
pub fn tube() -> Tube {
    Tube::from_pieces(
        [-43.0, -4.0],
        0.0,
        &[
            Piece::Straight(18.0),
            Piece::Arc {
                radius_mm: 20.0,
                turn_deg: 35.0,
            },
            Piece::Straight(8.0),
            Piece::Arc {
                radius_mm: 20.0,
                turn_deg: -35.0,
            },
            Piece::Straight(45.0),
        ],
        3.0,
    )
}

/// The S-bend in its 800 × 500 pixel image, a bright lumen on black.
pub fn phantom() -> SyntheticPhantom {
    SyntheticPhantom {
        width_px: 800,
        height_px: 500,
        mm_per_px: 0.1,
        tubes: vec![tube()],
        lumen_bright: true,
    }
}
