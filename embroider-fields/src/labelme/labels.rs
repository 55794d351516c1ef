//! The label grammar: `region-<N>`, `hole-<N>` and `direction-<N>` (see the module docs of
//! `labelme`).

/// What a label makes of a shape (see the module docs for the exact rules).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeRole {
    /// `region-<N>`.
    Region(u32),
    /// `hole-<N>`: a hole cut in region `N`.
    Hole(u32),
    /// `direction-<N>`.
    Direction(u32),
    /// Any other label.
    Other,
}

impl ShapeRole {
    /// Classifies a label. `Err` (with the reason) for `region-`/`hole-`/`direction-` followed by
    /// digits that are not a valid number: a leading zero, or a value above `u32::MAX`.
    pub fn parse(label: &str) -> Result<ShapeRole, String> {
        let (prefix, digits, make): (&str, &str, fn(u32) -> ShapeRole) =
            if let Some(d) = label.strip_prefix("region-") {
                ("region", d, ShapeRole::Region)
            } else if let Some(d) = label.strip_prefix("hole-") {
                ("hole", d, ShapeRole::Hole)
            } else if let Some(d) = label.strip_prefix("direction-") {
                ("direction", d, ShapeRole::Direction)
            } else {
                return Ok(ShapeRole::Other);
            };
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Ok(ShapeRole::Other);
        }
        let trimmed = digits.trim_start_matches('0');
        if digits.len() > 1 && trimmed.len() < digits.len() {
            let canonical = if trimmed.is_empty() { "0" } else { trimmed };
            return Err(format!(
                "label number {} has a leading zero; write {prefix}-{}",
                crate::error::shorten(digits),
                crate::error::shorten(canonical)
            ));
        }
        digits.parse::<u32>().map(make).map_err(|_| {
            let digits = crate::error::shorten(digits);
            format!("label number {digits} is too large (at most {})", u32::MAX)
        })
    }

    /// The label this role is written with (`Other` has none).
    pub fn label(&self) -> Option<String> {
        match self {
            ShapeRole::Region(n) => Some(format!("region-{n}")),
            ShapeRole::Hole(n) => Some(format!("hole-{n}")),
            ShapeRole::Direction(n) => Some(format!("direction-{n}")),
            ShapeRole::Other => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_roles_are_exact() {
        assert_eq!(ShapeRole::parse("region-0"), Ok(ShapeRole::Region(0)));
        assert_eq!(ShapeRole::parse("region-12"), Ok(ShapeRole::Region(12)));
        assert_eq!(ShapeRole::parse("hole-3"), Ok(ShapeRole::Hole(3)));
        assert_eq!(
            ShapeRole::parse("direction-10"),
            Ok(ShapeRole::Direction(10))
        );
        for other in [
            "region-1x",
            "region-",
            "region",
            "Region-1",
            "region-1 ",
            " region-1",
            "region--1",
            "region-+1",
            "region-1.0",
            "direction-1a",
            "hole-",
            "hole-1 ",
            "Hole-1",
            "holes-1",
            "eye",
            "",
        ] {
            assert_eq!(ShapeRole::parse(other), Ok(ShapeRole::Other), "{other}");
        }
        let e = ShapeRole::parse("region-01").unwrap_err();
        assert_eq!(e, "label number 01 has a leading zero; write region-1");
        let e = ShapeRole::parse("direction-00").unwrap_err();
        assert!(e.ends_with("write direction-0"), "{e}");
        let e = ShapeRole::parse("hole-07").unwrap_err();
        assert_eq!(e, "label number 07 has a leading zero; write hole-7");
        assert!(
            ShapeRole::parse("region-4294967296")
                .unwrap_err()
                .contains("too large")
        );
        assert_eq!(
            ShapeRole::parse("region-4294967295"),
            Ok(ShapeRole::Region(u32::MAX))
        );
        assert_eq!(ShapeRole::Region(3).label().as_deref(), Some("region-3"));
        assert_eq!(ShapeRole::Hole(3).label().as_deref(), Some("hole-3"));
    }
}
