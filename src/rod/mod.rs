//! The robot (sections of stiffness and magnetisation) and its planar magnetic-rod
//! equilibrium under the rig's fields.
