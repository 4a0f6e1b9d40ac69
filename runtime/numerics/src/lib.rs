//! Numerics: implicit DAE integration and Riccati equations. Knows nothing about power systems.
