//! fmuResourceLocation: a file URI (file:///abs/path, file:/abs/path or file://localhost/abs)
//! with percent-encoding, decoded to a path.

use std::path::PathBuf;

fn hex(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

fn percent_decode(s: &str) -> Result<Vec<u8>, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            match (
                b.get(i + 1).and_then(|x| hex(*x)),
                b.get(i + 2).and_then(|x| hex(*x)),
            ) {
                (Some(h), Some(l)) => out.push(h << 4 | l),
                _ => return Err(format!("bad percent-escape at byte {i} of {s:?}")),
            }
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    Ok(out)
}

/// The directory a resource URI names.
pub fn resource_path(uri: &str) -> Result<PathBuf, String> {
    let path = if let Some(rest) = uri.strip_prefix("file://") {
        if rest.starts_with('/') {
            rest
        } else if let Some(r) = rest.strip_prefix("localhost/") {
            &rest[rest.len() - r.len() - 1..]
        } else {
            return Err(format!("only local file URIs are supported, got {uri:?}"));
        }
    } else if let Some(rest) = uri.strip_prefix("file:") {
        if !rest.starts_with('/') {
            return Err(format!("not an absolute file URI: {uri:?}"));
        }
        rest
    } else {
        return Err(format!("not a file URI: {uri:?}"));
    };
    let bytes = percent_decode(path)?;
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStringExt;
        Ok(PathBuf::from(std::ffi::OsString::from_vec(bytes)))
    }
    #[cfg(not(unix))]
    {
        String::from_utf8(bytes)
            .map(PathBuf::from)
            .map_err(|_| format!("path of {uri:?} is not UTF-8"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_file_forms_and_percent_decoding() {
        let want = PathBuf::from("/tmp/my fmu/resources");
        assert_eq!(
            resource_path("file:///tmp/my%20fmu/resources").unwrap(),
            want
        );
        assert_eq!(resource_path("file:/tmp/my%20fmu/resources").unwrap(), want);
        assert_eq!(
            resource_path("file://localhost/tmp/my%20fmu/resources").unwrap(),
            want
        );
        assert_eq!(
            resource_path("file:///a%2Fb%c3%a9").unwrap(),
            PathBuf::from("/a/bé")
        );
    }

    #[test]
    fn other_uris_are_refused() {
        for bad in [
            "http://x/y",
            "file://server/share",
            "file:relative",
            "/plain/path",
            "file:///bad%2",
        ] {
            assert!(resource_path(bad).is_err(), "{bad}");
        }
    }
}
