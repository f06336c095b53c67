//! The rig: robot arms holding permanent magnets, and the electromagnet (`rig.json`).
