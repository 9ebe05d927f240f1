//! C literals of the model's numbers: each value written so that a C99 compiler reads back the
//! same bits (Rust's shortest round-trip decimal in exponent form; `f` marks a float).

/// A C precision: the type, its literal suffix, its `math.h` suffix and the names' suffix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Real {
    /// `double`: the reference precision.
    F64,
    /// `float`: for single-precision FPUs (Cortex-M4).
    F32,
}

impl Real {
    /// Both, in the order the source holds them.
    pub(crate) const ALL: [Real; 2] = [Real::F64, Real::F32];

    /// The C type.
    pub(crate) fn ty(self) -> &'static str {
        match self {
            Real::F64 => "double",
            Real::F32 => "float",
        }
    }

    /// The suffix of the names of this precision's functions, types and tables.
    pub(crate) fn suffix(self) -> &'static str {
        match self {
            Real::F64 => "f64",
            Real::F32 => "f32",
        }
    }

    /// The suffix of `math.h`'s functions (`sin`, `sinf`).
    pub(crate) fn math(self) -> &'static str {
        match self {
            Real::F64 => "",
            Real::F32 => "f",
        }
    }

    /// The macro that leaves this precision out of the build.
    pub(crate) fn guard(self) -> &'static str {
        match self {
            Real::F64 => "HEMOPINN_NO_F64",
            Real::F32 => "HEMOPINN_NO_F32",
        }
    }

    /// `value` as a literal of this precision: f64 exactly, f32 rounded to nearest once.
    pub(crate) fn literal(self, value: f64) -> String {
        match self {
            Real::F64 => format!("{value:e}"),
            Real::F32 => format!("{:e}f", value as f32),
        }
    }

    /// `values` as the body of an array initialiser, eight to a line.
    pub(crate) fn array(self, values: &[f64]) -> String {
        values
            .chunks(8)
            .map(|row| {
                let row: Vec<String> = row.iter().map(|&v| self.literal(v)).collect();
                format!("    {}", row.join(", "))
            })
            .collect::<Vec<_>>()
            .join(",\n")
    }
}

/// A site or other name as a C identifier part: ASCII letters and digits upper-cased, anything
/// else `_`.
pub(crate) fn identifier(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_uppercase()
            } else {
                '_'
            }
        })
        .collect()
}

/// `text` safe inside a C block comment (no `*/`, no control characters).
pub(crate) fn comment(text: &str) -> String {
    text.replace("*/", "* /")
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_read_back_as_the_same_bits() {
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            -13_332.238_741_5,
            1e-300,
            6.02e23,
            std::f64::consts::PI,
        ] {
            let text = Real::F64.literal(v);
            assert_eq!(text.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{text}");
            let text = Real::F32.literal(v);
            let back: f32 = text.trim_end_matches('f').parse().unwrap();
            assert_eq!(back.to_bits(), (v as f32).to_bits(), "{text}");
        }
        assert_eq!(Real::F32.literal(0.5), "5e-1f");
        assert_eq!(identifier("aortic root-2"), "AORTIC_ROOT_2");
        assert_eq!(comment("a */ b\n"), "a * / b ");
    }
}
