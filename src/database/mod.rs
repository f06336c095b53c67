//! The shape/TDA database: simulated sweeps of achievable body shapes and queries.
