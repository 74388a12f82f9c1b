//! Quantities as messages show them: byte counts ([`Size`]), durations ([`Seconds`]) and
//! counts ([`Count`]). A leaf: it knows no other module.

use std::fmt;

/// A byte count shown as `7.2 GiB`, `512.0 MiB`, `640 B`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Size(pub u64);

impl fmt::Display for Size {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const UNITS: [&str; 6] = ["KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
        if self.0 < 1024 {
            return write!(f, "{} B", self.0);
        }
        let mut x = self.0 as f64 / 1024.0;
        let mut unit = 0;
        while x >= 1024.0 && unit + 1 < UNITS.len() {
            x /= 1024.0;
            unit += 1;
        }
        write!(f, "{x:.1} {}", UNITS[unit])
    }
}

/// Seconds shown as `13.0 s`, `2.5 h`, `3.1 days`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Seconds(pub f64);

impl fmt::Display for Seconds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.0;
        if s < 1e-3 {
            write!(f, "{:.1} µs", s * 1e6)
        } else if s < 1.0 {
            write!(f, "{:.1} ms", s * 1e3)
        } else if s < 3600.0 {
            write!(f, "{s:.1} s")
        } else if s < 86400.0 * 2.0 {
            write!(f, "{:.1} h", s / 3600.0)
        } else if s < 86400.0 * 1e4 {
            write!(f, "{:.1} days", s / 86400.0)
        } else {
            write!(f, "{:.1e} days", s / 86400.0)
        }
    }
}

/// A count shown as `512`, `33.5 k`, `67.1 M`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Count(pub u64);

impl fmt::Display for Count {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            n if n < 10_000 => write!(f, "{n}"),
            n if n < 1_000_000 => write!(f, "{:.1} k", n as f64 / 1e3),
            n if n < 1_000_000_000 => write!(f, "{:.1} M", n as f64 / 1e6),
            n => write!(f, "{:.1} G", n as f64 / 1e9),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_display_in_binary_units() {
        assert_eq!(Size(640).to_string(), "640 B");
        assert_eq!(Size(3 << 29).to_string(), "1.5 GiB");
        assert_eq!(Size(512 << 20).to_string(), "512.0 MiB");
    }
}
