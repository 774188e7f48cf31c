//! fmuResourceLocation: a file URI (file:///abs/path, file:/abs/path, file://localhost/abs,
//! percent-encoded), parsed with the `url` crate and decoded to the resources directory. On
//! Windows a drive letter starts the path (file:///C:/dir becomes C:/dir).

use percent_encoding::percent_decode_str;
use std::path::PathBuf;
use url::Url;

/// How a decoded URI path becomes a file path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathStyle {
    /// /abs/path.
    Posix,
    /// C:/abs/path (a path without a drive letter stays rooted: /abs/path).
    Windows,
}

impl PathStyle {
    /// The style of the platform this binary runs on.
    pub const NATIVE: PathStyle = if cfg!(windows) {
        PathStyle::Windows
    } else {
        PathStyle::Posix
    };
}

fn is_drive(segment: &str) -> bool {
    let b = segment.as_bytes();
    b.len() == 2 && b[0].is_ascii_alphabetic() && (b[1] == b':' || b[1] == b'|')
}

/// The directory a resource URI names, for this platform.
pub fn resource_path(uri: &str) -> Result<PathBuf, String> {
    resource_path_in(uri, PathStyle::NATIVE)
}

/// The directory a resource URI names, as a path of `style`.
pub fn resource_path_in(uri: &str, style: PathStyle) -> Result<PathBuf, String> {
    let url = Url::parse(uri).map_err(|e| format!("\"{uri}\" is not a URI ({e})"))?;
    if url.scheme() != "file" {
        return Err(format!("\"{uri}\" is not a file URI"));
    }
    match url.host_str() {
        None | Some("") | Some("localhost") => {}
        Some(host) => {
            return Err(format!(
                "\"{uri}\" names the host \"{host}\": only local file URIs are supported"
            ))
        }
    }
    let segments: Vec<&str> = url
        .path_segments()
        .map(Iterator::collect)
        .unwrap_or_default();
    let mut bytes = Vec::with_capacity(uri.len());
    for (k, segment) in segments.iter().enumerate() {
        if k == 0 && style == PathStyle::Windows && is_drive(segment) {
            bytes.extend_from_slice(&segment.as_bytes()[..1]);
            bytes.push(b':');
            if segments.len() == 1 {
                bytes.push(b'/');
            }
            continue;
        }
        bytes.push(b'/');
        bytes.extend(percent_decode_str(segment));
    }
    if bytes.is_empty() {
        bytes.push(b'/');
    }
    path_from_bytes(bytes, style).ok_or_else(|| format!("the path of \"{uri}\" is not UTF-8"))
}

fn path_from_bytes(bytes: Vec<u8>, style: PathStyle) -> Option<PathBuf> {
    #[cfg(unix)]
    if style == PathStyle::Posix {
        use std::os::unix::ffi::OsStringExt;
        return Some(PathBuf::from(std::ffi::OsString::from_vec(bytes)));
    }
    let _ = style;
    String::from_utf8(bytes).ok().map(PathBuf::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn posix(uri: &str) -> Result<PathBuf, String> {
        resource_path_in(uri, PathStyle::Posix)
    }

    fn windows(uri: &str) -> Result<PathBuf, String> {
        resource_path_in(uri, PathStyle::Windows)
    }

    #[test]
    fn the_three_file_forms_and_percent_decoding() {
        let want = PathBuf::from("/tmp/my fmu/resources");
        for uri in [
            "file:///tmp/my%20fmu/resources",
            "file:/tmp/my%20fmu/resources",
            "file://localhost/tmp/my%20fmu/resources",
            "FILE:///tmp/my%20fmu/resources",
        ] {
            assert_eq!(posix(uri).unwrap(), want, "{uri}");
        }
        assert_eq!(
            posix("file:///a%2Fb%c3%a9").unwrap(),
            PathBuf::from("/a/bé")
        );
        assert_eq!(posix("file:///").unwrap(), PathBuf::from("/"));
        #[cfg(unix)]
        {
            use std::os::unix::ffi::OsStrExt;
            let p = posix("file:///x%FF").unwrap();
            assert_eq!(
                p.as_os_str().as_bytes(),
                b"/x\xff",
                "not UTF-8, kept as bytes"
            );
        }
    }

    #[test]
    fn windows_drive_letters_start_the_path() {
        assert_eq!(
            windows("file:///C:/Users/me/My%20FMU/resources").unwrap(),
            PathBuf::from("C:/Users/me/My FMU/resources")
        );
        assert_eq!(windows("file:/d:/r").unwrap(), PathBuf::from("d:/r"));
        assert_eq!(windows("file:///C|/r").unwrap(), PathBuf::from("C:/r"));
        assert_eq!(windows("file:///C:").unwrap(), PathBuf::from("C:/"));
        assert_eq!(windows("file:///tmp/r").unwrap(), PathBuf::from("/tmp/r"));
        // Posix keeps the drive letter as a directory name.
        assert_eq!(posix("file:///C:/r").unwrap(), PathBuf::from("/C:/r"));
        assert!(windows("file:///x%FF").is_err(), "a Windows path is UTF-8");
    }

    #[test]
    fn other_uris_are_refused_with_a_reason() {
        for (bad, why) in [
            ("http://x/y", "not a file URI"),
            ("file://server/share", "names the host \"server\""),
            ("/plain/path", "is not a URI"),
            ("", "is not a URI"),
        ] {
            let e = posix(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }
}
