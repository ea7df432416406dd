//! THÖR human-motion data (Rudenko et al., RA-L 2020), as the pre-processed 2.5 Hz CSV:
//! no header, 6 columns `time [s from run start], track id, x [m], y [m], velocity [m/s],
//! motion angle [rad]`. Track ids of Experiment 3 (the three-obstacle room) are `3xxxx`.

use std::path::Path;

use super::{read_text, read_tracks, split_fields, Format};
use crate::data::{DataError, Track};

const COLUMNS: [&str; 6] = ["time", "id", "x", "y", "velocity", "motion angle"];

/// Parse the text of a THÖR CSV (`file` names it in errors).
pub fn parse(file: &str, text: &str) -> Result<Vec<Track>, DataError> {
    read_tracks(file, text, Format::Thor, &COLUMNS, split_fields, |v| (v[0], v[2], v[3]))
}

/// Load a THÖR CSV.
pub fn load(path: &Path) -> Result<Vec<Track>, DataError> {
    parse(&path.display().to_string(), &read_text(path)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_and_rejects() {
        let text = "0.02,32001,3.638,5.071,0.0,0.0\n0.43,32001,3.632,5.068,0.0,0.0\n0.02,32002,1,2,0,0\n";
        let t = parse("t.csv", text).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].times, vec![0.02, 0.43]);
        assert_eq!(t[1].points, vec![[1.0, 2.0]]);
        let e = parse("t.csv", "1351040400.991,9551000,-22.174,2.548,0.781,1.971\n").unwrap_err();
        assert!(matches!(e, DataError::OtherFormat { line: 1, .. }) && e.to_string().contains("ATC 1 Hz"));
        let e = parse("t.csv", "0.02,32001,3.638,5.071,0.0,0.0\n0.43,32001,x,5.068,0.0,0.0\n").unwrap_err();
        assert!(
            matches!(
                e,
                DataError::BadNumber {
                    line: 2,
                    column: 3,
                    field: "x",
                    ..
                }
            ),
            "{e}"
        );
        let e = parse("t.csv", "0.02,32001,3.638,5.071,0.0,0.0,7\n").unwrap_err();
        assert!(
            matches!(e, DataError::WrongColumnCount { line: 1, found: 7, .. }),
            "{e}"
        );
        let e = parse("t.csv", "-10,3,-9.9,2.98,\n").unwrap_err();
        assert!(e.to_string().contains("Implicit-Crowds output"), "{e}");
    }
}
