//! Shape descriptors of a free-part centerline: tip angle, TDA and body-shape class.
