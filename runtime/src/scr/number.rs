//! Numbers as the SCR server writes them (C++ `operator<<`, precision 6, i.e.
//! `printf("%g")`) and as it reads them, into and out of fixed buffers.

use core::fmt::Write as _;

use super::EmitError;

/// C++ `ostream` default precision, used by the SCR server for every float.
const PRECISION: i32 = 6;

pub(crate) fn parse_f32(token: &[u8]) -> Option<f32> {
    core::str::from_utf8(token).ok()?.parse().ok()
}

/// Like C++ `>> int`: an integer, or a float truncated toward zero.
pub(crate) fn parse_i32(token: &[u8]) -> Option<i32> {
    let text = core::str::from_utf8(token).ok()?;
    if let Ok(i) = text.parse() {
        return Some(i);
    }
    let f: f64 = text.parse().ok()?;
    (f.is_finite() && f.abs() < i32::MAX as f64).then_some(f as i32)
}

/// Appends to a caller's buffer; running out of room is an [`EmitError`].
pub(crate) struct Writer<'b> {
    buf: &'b mut [u8],
    len: usize,
}

impl<'b> Writer<'b> {
    pub(crate) fn new(buf: &'b mut [u8]) -> Self {
        Writer { buf, len: 0 }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    pub(crate) fn bytes(&mut self, bytes: &[u8]) -> Result<(), EmitError> {
        let end = self.len + bytes.len();
        let dst = self.buf.get_mut(self.len..end).ok_or(EmitError)?;
        dst.copy_from_slice(bytes);
        self.len = end;
        Ok(())
    }

    pub(crate) fn int(&mut self, v: i32) -> Result<(), EmitError> {
        write!(self, "{v}").map_err(|_| EmitError)
    }

    /// `%g` with precision 6: the shorter of fixed and exponent notation,
    /// trailing zeros removed, exponent with sign and at least two digits.
    pub(crate) fn float(&mut self, v: f32) -> Result<(), EmitError> {
        if v.is_nan() {
            return self.bytes(if v.is_sign_negative() { b"-nan" } else { b"nan" });
        }
        if v.is_infinite() {
            return self.bytes(if v < 0.0 { b"-inf" } else { b"inf" });
        }
        if v == 0.0 {
            return self.bytes(if v.is_sign_negative() { b"-0" } else { b"0" });
        }
        // The exponent %g picks is the one of the value rounded to 6 digits.
        let mut sci = [0u8; 32];
        let mut s = Writer::new(&mut sci);
        write!(s, "{:.*e}", (PRECISION - 1) as usize, v).map_err(|_| EmitError)?;
        let sci_len = s.len();
        let sci = &sci[..sci_len];
        let e_at = sci.iter().position(|&b| b == b'e').ok_or(EmitError)?;
        let exp = parse_i32(&sci[e_at + 1..]).ok_or(EmitError)?;
        if !(-4..PRECISION).contains(&exp) {
            self.bytes(strip_zeros(&sci[..e_at]))?;
            let sign = if exp < 0 { '-' } else { '+' };
            write!(self, "e{sign}{:02}", exp.unsigned_abs()).map_err(|_| EmitError)
        } else {
            let mut fixed = [0u8; 48];
            let mut f = Writer::new(&mut fixed);
            write!(f, "{:.*}", (PRECISION - 1 - exp) as usize, v).map_err(|_| EmitError)?;
            let n = f.len();
            self.bytes(strip_zeros(&fixed[..n]))
        }
    }
}

impl Writer<'_> {
    /// The shortest text that reads back as exactly `v`: what a client sends,
    /// so an action reaches the server bit for bit (`%g` would keep 6 digits).
    /// Plain decimals in 1e-5..1e7, exponent form outside.
    pub(crate) fn float_exact(&mut self, v: f32) -> Result<(), EmitError> {
        if !v.is_finite() || v == 0.0 {
            return self.float(v);
        }
        let r = if (1e-5..1e7).contains(&v.abs()) { write!(self, "{v}") } else { write!(self, "{v:e}") };
        r.map_err(|_| EmitError)
    }
}

impl core::fmt::Write for Writer<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        self.bytes(s.as_bytes()).map_err(|_| core::fmt::Error)
    }
}

/// `1.50000` -> `1.5`, `2.00000` -> `2`; digits without a point stay.
fn strip_zeros(digits: &[u8]) -> &[u8] {
    if !digits.contains(&b'.') {
        return digits;
    }
    let mut end = digits.len();
    while end > 0 && digits[end - 1] == b'0' {
        end -= 1;
    }
    if end > 0 && digits[end - 1] == b'.' {
        end -= 1;
    }
    &digits[..end]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(v: f32) -> heapless::String<32> {
        let mut buf = [0u8; 32];
        let mut w = Writer::new(&mut buf);
        w.float(v).unwrap();
        let n = w.len();
        heapless::String::try_from(core::str::from_utf8(&buf[..n]).unwrap()).unwrap()
    }

    #[test]
    fn matches_printf_g() {
        // Expected strings are what `printf("%g", (double)x)` prints for the
        // f32 nearest to x.
        let cases: &[(f32, &str)] = &[
            (0.0039584, "0.0039584"),
            (-1.14492e-06, "-1.14492e-06"),
            (2032.56, "2032.56"),
            (942.478, "942.478"),
            (200.0, "200"),
            (-0.982, "-0.982"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e+06"),
            (0.0001, "0.0001"),
            (0.00001, "1e-05"),
            (-0.0, "-0"),
            (1e30, "1e+30"),
            (0.1, "0.1"),
            (999999.5, "1e+06"),
            (f32::INFINITY, "inf"),
        ];
        for &(v, want) in cases {
            assert_eq!(g(v).as_str(), want, "{v:e}");
        }
    }

    #[test]
    fn parses_like_the_server() {
        assert_eq!(parse_f32(b"-1.14492e-06"), Some(-1.14492e-06));
        assert_eq!(parse_f32(b"-0").map(|v| v.is_sign_negative()), Some(true));
        assert_eq!(parse_f32(b"1x"), None);
        assert_eq!(parse_i32(b"3"), Some(3));
        assert_eq!(parse_i32(b"2.7"), Some(2));
        assert_eq!(parse_i32(b"-1.0"), Some(-1));
        assert_eq!(parse_i32(b"nan"), None);
        assert_eq!(parse_i32(b"1e20"), None);
    }

    #[test]
    fn exact_floats_read_back_bit_for_bit() {
        for v in [-5.000007f32, 0.1, 1e-30, -3.4e38, 123456.79, 1e-5, 9999999.0, f32::MIN_POSITIVE] {
            let mut buf = [0u8; 32];
            let mut w = Writer::new(&mut buf);
            w.float_exact(v).unwrap();
            let n = w.len();
            assert_eq!(parse_f32(&buf[..n]).map(f32::to_bits), Some(v.to_bits()), "{v:e}");
        }
    }

    #[test]
    fn full_buffer_is_an_error() {
        let mut buf = [0u8; 3];
        let mut w = Writer::new(&mut buf);
        assert_eq!(w.float(2032.56), Err(EmitError));
    }
}
