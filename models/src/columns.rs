//! The reader of the project's two-column CSV files (an inflow `t_s,q_m3_s`, a radial
//! recording `time_s,pressure_mmhg`): a header row, then one row of two numbers per sample;
//! blank lines are skipped. Written here rather than with the `csv` crate: the files are two
//! numeric columns, and the errors must name the line and the column in the caller's terms.

/// The two columns of `text` under the header `names` (spaces in the header ignored), or a
/// message naming the line and the column at fault; `what` names the file in the message of
/// an empty one.
pub fn two_columns(text: &str, names: [&str; 2], what: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let header = format!("{},{}", names[0], names[1]);
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, h)) if h.trim().replace(' ', "") == header => {}
        Some((_, h)) => return Err(format!("header must be '{header}', found '{h}'")),
        None => return Err(format!("the {what} file is empty")),
    }
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for (n, line) in lines {
        let mut cols = line.split(',').map(str::trim);
        let mut num = |name: &str| -> Result<f64, String> {
            let s = cols
                .next()
                .ok_or_else(|| format!("line {}: missing column {name}", n + 1))?;
            s.parse::<f64>()
                .map_err(|_| format!("line {}: {name} = '{s}' is not a number", n + 1))
        };
        a.push(num(names[0])?);
        b.push(num(names[1])?);
        if cols.next().is_some() {
            return Err(format!("line {}: more than the two columns {header}", n + 1));
        }
    }
    Ok((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_read_and_every_fault_names_its_line() {
        let names = ["t_s", "q_m3_s"];
        let (t, q) = two_columns("t_s, q_m3_s\n0,1\n\n0.5,2.5\n", names, "inflow").unwrap();
        assert_eq!((t, q), (vec![0.0, 0.5], vec![1.0, 2.5]));
        for (text, message) in [
            ("", "the inflow file is empty"),
            ("t,q\n0,1\n", "header must be 't_s,q_m3_s', found 't,q'"),
            ("t_s,q_m3_s\n0,1\n0.5\n", "line 3: missing column q_m3_s"),
            ("t_s,q_m3_s\n0,x\n", "line 2: q_m3_s = 'x' is not a number"),
            ("t_s,q_m3_s\n0,1,2\n", "line 2: more than the two columns t_s,q_m3_s"),
        ] {
            assert_eq!(two_columns(text, names, "inflow").unwrap_err(), message);
        }
    }
}
