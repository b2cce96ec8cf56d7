//! The report's text helpers: HTML escaping, numbers and settings as text.

/// A setting's value as text (`n/a` where it does not apply).
pub(super) fn value_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            format!("{x}")
        }
        serde_json::Value::Null => "n/a".into(),
        other => other.to_string(),
    }
}

pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

pub(super) fn fmt(x: f64) -> String {
    if x.is_finite() {
        format!("{x:+.4}")
    } else {
        "–".into()
    }
}

/// A picture of the report: its file stem and caption.
pub(super) type Picture = (String, String);
