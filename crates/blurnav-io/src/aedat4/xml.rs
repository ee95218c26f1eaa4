//! Just enough XML for the AEDAT4 info node: `<node name=… path=…>` nesting
//! and `<attr key=… type=…>value</attr>` leaves. Hand-written because the
//! node is machine-written by DV with a fixed shape and no other part of
//! blurnav needs XML.

/// One output stream described in the info node.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct StreamInfo {
    pub(crate) id: i32,
    pub(crate) type_identifier: String,
    pub(crate) size_x: Option<u32>,
    pub(crate) size_y: Option<u32>,
    pub(crate) source: Option<String>,
    pub(crate) ts_offset: Option<i64>,
}

fn attr_value<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!("{name}=\"");
    let i = tag.find(&key)? + key.len();
    let rest = &tag[i..];
    Some(&rest[..rest.find('"')?])
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The streams under `outInfo`, by numeric node name.
pub(crate) fn streams(xml: &str) -> Vec<StreamInfo> {
    let mut out: Vec<StreamInfo> = Vec::new();
    // Stack of node names from the root.
    let mut stack: Vec<String> = Vec::new();
    let mut rest = xml;
    while let Some(lt) = rest.find('<') {
        rest = &rest[lt..];
        let Some(gt) = rest.find('>') else { break };
        let tag = &rest[1..gt];
        let after = &rest[gt + 1..];
        if let Some(close) = tag.strip_prefix('/') {
            if close.trim() == "node" {
                stack.pop();
            }
            rest = after;
            continue;
        }
        if tag.starts_with("node") {
            if !tag.ends_with('/') {
                stack.push(attr_value(tag, "name").unwrap_or("").to_string());
            }
        } else if tag.starts_with("attr") {
            let key = attr_value(tag, "key").unwrap_or("");
            let end = after.find("</attr>").unwrap_or(0);
            let value = unescape(after[..end].trim());
            // outInfo/<id>[/info]
            let pos = stack.iter().position(|n| n == "outInfo");
            if let Some(p) = pos
                && let Some(id) = stack.get(p + 1).and_then(|s| s.parse::<i32>().ok())
            {
                let in_info = stack.get(p + 2).is_some_and(|s| s == "info");
                let idx = match out.iter().position(|s| s.id == id) {
                    Some(i) => i,
                    None => {
                        out.push(StreamInfo {
                            id,
                            ..StreamInfo::default()
                        });
                        out.len() - 1
                    }
                };
                let s = &mut out[idx];
                match (in_info, key) {
                    (false, "typeIdentifier") => s.type_identifier = value,
                    (true, "sizeX") => s.size_x = value.parse().ok(),
                    (true, "sizeY") => s.size_y = value.parse().ok(),
                    (true, "source") => s.source = Some(value),
                    (true, "tsOffset") => s.ts_offset = value.parse().ok(),
                    _ => {}
                }
            }
        }
        rest = after;
    }
    out.sort_by_key(|s| s.id);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_streams() {
        let x = r#"<dv version="2.0"><node name="outInfo" path="/o/"><node name="2" path="/o/2/">
<attr key="typeIdentifier" type="string">EVTS</attr><node name="info" path="/o/2/info/">
<attr key="sizeX" type="int">346</attr><attr key="source" type="string">A&amp;B</attr></node></node>
<node name="0" path="/o/0/"><attr key="typeIdentifier" type="string">IMUS</attr></node></node></dv>"#;
        let s = streams(x);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].id, 0);
        assert_eq!(s[1].type_identifier, "EVTS");
        assert_eq!(s[1].size_x, Some(346));
        assert_eq!(s[1].source.as_deref(), Some("A&B"));
        assert!(streams("<node name=\"outInfo\"><attr key=").is_empty());
    }
}
