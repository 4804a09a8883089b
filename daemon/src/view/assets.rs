//! The page and its scripts, embedded in the binary: the view serves these and nothing
//! else (no path reaches the file system). three.js r170 (MIT) is vendored in
//! `assets/view/vendor/three/` with its licence; see the README there.

/// One embedded file.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Asset {
    /// The URL path it is served at.
    pub(crate) path: &'static str,
    /// Its `Content-Type`.
    pub(crate) content_type: &'static str,
    /// Its bytes.
    pub(crate) bytes: &'static [u8],
}

/// The page, with `{{TOKEN}}` and `{{NONCE}}` filled in per run.
pub(crate) const PAGE_TEMPLATE: &str = include_str!("../../../assets/view/index.html");

/// Every asset under `/assets/`.
pub(crate) const ASSETS: &[Asset] = &[
    Asset {
        path: "/assets/app.js",
        content_type: "text/javascript; charset=utf-8",
        bytes: include_bytes!("../../../assets/view/app.js"),
    },
    Asset {
        path: "/assets/style.css",
        content_type: "text/css; charset=utf-8",
        bytes: include_bytes!("../../../assets/view/style.css"),
    },
    Asset {
        path: "/assets/three.module.min.js",
        content_type: "text/javascript; charset=utf-8",
        bytes: include_bytes!("../../../assets/view/vendor/three/three.module.min.js"),
    },
    Asset {
        path: "/assets/OrbitControls.js",
        content_type: "text/javascript; charset=utf-8",
        bytes: include_bytes!("../../../assets/view/vendor/three/OrbitControls.js"),
    },
    Asset {
        path: "/assets/three-LICENSE.txt",
        content_type: "text/plain; charset=utf-8",
        bytes: include_bytes!("../../../assets/view/vendor/three/LICENSE"),
    },
];

/// The asset served at `path`, matched exactly.
pub(crate) fn asset(path: &str) -> Option<&'static Asset> {
    ASSETS.iter().find(|a| a.path == path)
}

/// The page of one run: the token and the nonce of its inline import map.
pub(crate) fn page(token: &str, nonce: &str) -> String {
    PAGE_TEMPLATE
        .replace("{{TOKEN}}", token)
        .replace("{{NONCE}}", nonce)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_exact_asset_paths_are_served() {
        assert!(asset("/assets/app.js").is_some());
        for path in [
            "/assets/../Cargo.toml",
            "/assets/app.js/",
            "/assets//app.js",
            "/assets/%2e%2e/app.js",
            "/etc/passwd",
            "/assets/",
        ] {
            assert!(asset(path).is_none(), "{path}");
        }
    }

    #[test]
    fn the_page_carries_the_token_and_the_nonce() {
        let page = page("abc123", "n0nce");
        assert!(page.contains("content=\"abc123\""), "token meta");
        assert!(page.contains("nonce=\"n0nce\""), "import map nonce");
        assert!(!page.contains("{{"), "every placeholder is filled");
    }
}
