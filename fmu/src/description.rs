//! What both model descriptions state about the FMU (version, authors, licence, default
//! experiment) and how they are stamped: the token (FMI 2.0 guid, FMI 3.0 instantiationToken),
//! a 128-bit FNV-1a hash of the description's own text with the token and the generation time
//! blank, so any change of a variable, a start value, a bound or a capability changes it, and
//! rebuilding the same model does not; and generationDateAndTime.

use crate::logging::LOG_CATEGORIES;
use crate::text::{real_text, xml_escape};
use crate::variables::UNITS;
use safehri::config::Config;
use std::fmt::Write;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// The FMU's version (the crate's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// The authors, as in the copyright notice.
pub const AUTHOR: &str = "The safehri developers";
/// The copyright attribute.
pub const COPYRIGHT: &str = "Copyright (c) The safehri developers";
/// The license attribute (the crate's SPDX expression; LICENSE-MIT and LICENSE-APACHE).
pub const LICENSE: &str = env!("CARGO_PKG_LICENSE");
/// Default stop time of the DefaultExperiment (s).
pub const DEFAULT_STOP_TIME: f64 = 20.0;

/// What stands for the token while it is hashed.
pub const TOKEN_PLACEHOLDER: &str = "@GUID@";
/// What stands for generationDateAndTime while the token is hashed.
pub const DATE_PLACEHOLDER: &str = "@DATE@";

/// The sections both model descriptions write alike, in their order after the interface
/// element: UnitDefinitions (every unit the variables use, in SI base units), then
/// `type_definitions` (a standard's own TypeDefinitions element, or nothing), LogCategories
/// and DefaultExperiment (`Config::default().dt` as the step).
pub fn write_shared_sections(s: &mut String, type_definitions: &str) {
    s.push_str("  <UnitDefinitions>\n");
    for (name, base) in UNITS {
        let exponents: String = base
            .iter()
            .map(|(unit, e)| format!(" {unit}=\"{e}\""))
            .collect();
        let _ = writeln!(
            s,
            "    <Unit name=\"{}\">\n      <BaseUnit{exponents}/>\n    </Unit>",
            xml_escape(name)
        );
    }
    s.push_str("  </UnitDefinitions>\n");
    s.push_str(type_definitions);
    s.push_str("  <LogCategories>\n");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(
            s,
            "    <Category name=\"{name}\" description=\"{}\"/>",
            xml_escape(description)
        );
    }
    s.push_str("  </LogCategories>\n");
    let _ = writeln!(
        s,
        "  <DefaultExperiment startTime=\"0.0\" stopTime=\"{}\" stepSize=\"{}\"/>",
        real_text(DEFAULT_STOP_TIME),
        real_text(Config::default().dt)
    );
}

/// FNV-1a, 128 bits.
pub fn fnv1a_128(bytes: &[u8]) -> u128 {
    const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
    const PRIME: u128 = 0x0000000001000000000000000000013B;
    bytes
        .iter()
        .fold(OFFSET, |h, b| (h ^ *b as u128).wrapping_mul(PRIME))
}

/// A 128-bit hash as a GUID: `{8-4-4-4-12}` hex digits.
pub fn format_guid(h: u128) -> String {
    let hex = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

/// The token of a description rendered with `TOKEN_PLACEHOLDER` and `DATE_PLACEHOLDER`.
pub fn token_of(blank_description: &str) -> String {
    format_guid(fnv1a_128(blank_description.as_bytes()))
}

/// generationDateAndTime: `SOURCE_DATE_EPOCH` (seconds since 1970, for reproducible
/// archives) when it is set, otherwise now; UTC, to the second.
pub fn generation_date_and_time() -> String {
    date_and_time(std::env::var("SOURCE_DATE_EPOCH").ok().as_deref())
}

/// The time `epoch` (seconds since 1970, as text) names, or now when it is None or not a
/// number; UTC, to the second.
fn date_and_time(epoch: Option<&str>) -> String {
    let when = epoch
        .and_then(|s| s.trim().parse::<u64>().ok())
        .map(|secs| UNIX_EPOCH + Duration::from_secs(secs))
        .unwrap_or_else(SystemTime::now);
    humantime::format_rfc3339_seconds(when).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hash against FNV-1a-128 test vectors (computed with Python's integers).
    #[test]
    fn the_token_hash_is_fnv1a_128() {
        assert_eq!(fnv1a_128(b""), 0x6c62272e07bb014262b821756295c58d);
        assert_eq!(fnv1a_128(b"a"), 0xd228cb696f1a8caf78912b704e4a8964);
        assert_eq!(fnv1a_128(b"foobar"), 0x343e1662793c64bf6f0d3597ba446f18);
        assert_eq!(
            format_guid(0x0123456789abcdef0011223344556677),
            "{01234567-89ab-cdef-0011-223344556677}"
        );
    }

    #[test]
    fn generation_time_is_utc_to_the_second_and_honours_source_date_epoch() {
        assert_eq!(date_and_time(Some("0")), "1970-01-01T00:00:00Z");
        assert_eq!(date_and_time(Some("1700000000")), "2023-11-14T22:13:20Z");
        for now in [date_and_time(None), date_and_time(Some("soon"))] {
            assert_eq!(now.len(), "2024-01-02T03:04:05Z".len(), "{now}");
            assert!(now.ends_with('Z') && now.as_bytes()[10] == b'T', "{now}");
            assert!(now.as_str() > "2024", "{now}");
        }
    }
}
