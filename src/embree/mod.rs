//! Safe wrapper over Debian's Embree 3.13.5.
