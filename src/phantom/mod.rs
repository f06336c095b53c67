//! Phantom images: loading, lumen segmentation, centerline, half-width and walls.
