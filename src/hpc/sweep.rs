//! `--set key=v1,v2,...` arguments and their cartesian product.

/// `text` split at the commas outside brackets and braces, so that a YAML flow value such as
/// `{origin: [0,0,0], size: [50,50,50]}` stays one value.
fn split_values(text: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut depth = 0i32;
    for c in text.chars() {
        match c {
            '[' | '{' => depth += 1,
            ']' | '}' => depth -= 1,
            ',' if depth <= 0 => {
                out.push(String::new());
                continue;
            }
            _ => {}
        }
        out.last_mut().expect("one value at least").push(c);
    }
    out.into_iter().map(|v| v.trim().to_string()).collect()
}

/// Parse one `--set` argument: a dotted key, '=', values separated by commas (outside
/// brackets and braces).
pub fn parse_set(arg: &str) -> Result<(String, Vec<String>), String> {
    let Some((key, values)) = arg.split_once('=') else {
        return Err(format!(
            "--set {arg}: expected key=value[,value...] such as particles.diameter=8um,12um"
        ));
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(format!(
            "--set {arg}: expected a dotted manifest key such as particles.diameter before '='"
        ));
    }
    let values = split_values(values);
    if values.iter().any(|v| v.is_empty()) {
        return Err(format!("--set {arg}: empty value in the list"));
    }
    Ok((key.to_string(), values))
}

/// Every combination of the swept values, the last key varying fastest; one empty
/// combination when nothing is swept.
pub fn product(sets: &[(String, Vec<String>)]) -> Vec<Vec<(String, String)>> {
    let mut out: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for (key, values) in sets {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                values.iter().map(move |v| {
                    let mut c = prefix.clone();
                    c.push((key.clone(), v.clone()));
                    c
                })
            })
            .collect();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_parse_and_multiply() {
        let a = parse_set("particles.diameter=8 um, 12 um").unwrap();
        assert_eq!(a.1, vec!["8 um", "12 um"]);
        let b = parse_set("flow.axis=x,y").unwrap();
        let p = product(&[a, b]);
        assert_eq!(p.len(), 4);
        assert_eq!(
            p[1],
            vec![
                ("particles.diameter".to_string(), "8 um".to_string()),
                ("flow.axis".to_string(), "y".to_string())
            ]
        );
        assert_eq!(product(&[]), vec![Vec::new()]);
        let crop = parse_set(
            "image.crop={origin: [0,0,0], size: [50,50,50]},{origin: [1,1,1], size: [9,9,9]}",
        )
        .unwrap();
        assert_eq!(
            crop.1,
            vec![
                "{origin: [0,0,0], size: [50,50,50]}",
                "{origin: [1,1,1], size: [9,9,9]}"
            ]
        );
        assert_eq!(
            parse_set("flow.axis").unwrap_err(),
            "--set flow.axis: expected key=value[,value...] such as particles.diameter=8um,12um"
        );
        assert_eq!(
            parse_set("flow..axis=x").unwrap_err(),
            "--set flow..axis=x: expected a dotted manifest key such as particles.diameter before '='"
        );
        assert_eq!(
            parse_set("flow.axis=x,,y").unwrap_err(),
            "--set flow.axis=x,,y: empty value in the list"
        );
    }
}
