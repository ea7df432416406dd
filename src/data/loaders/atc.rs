//! ATC shopping-centre tracking data (Brščić et al., IEEE THMS 2013).
//!
//! * Raw day CSV (`atc-2012MMDD.csv`, the files the paper used): no header, 8 columns
//!   `time [s, unix], person id, x [mm], y [mm], z [mm], velocity [mm/s], motion angle [rad],
//!   facing angle [rad]`. Positions are converted to metres (`x / 1000`).
//! * 1 Hz processed CSV (the hourly files of `online-mod_1hz_20121024/`): no header, 6 columns
//!   `time [s, unix], person id, x [m], y [m], velocity [m/s], motion angle [rad]`.
//!
//! Rows are grouped by person id (tracks in order of first appearance) and sorted by time.

use std::path::Path;

use super::{read_text, read_tracks, split_fields, Format};
use crate::data::{DataError, Track};

const RAW_COLUMNS: [&str; 8] = ["time", "id", "x", "y", "z", "velocity", "motion angle", "facing angle"];
const HZ_COLUMNS: [&str; 6] = ["time", "id", "x", "y", "velocity", "motion angle"];

/// Parse the text of an ATC raw day CSV (`file` names it in errors); positions in metres.
pub fn parse_raw(file: &str, text: &str) -> Result<Vec<Track>, DataError> {
    read_tracks(file, text, Format::AtcRaw, &RAW_COLUMNS, split_fields, |v| {
        (v[0], v[2] / 1000.0, v[3] / 1000.0)
    })
}

/// Load an ATC raw day CSV.
pub fn load_raw(path: &Path) -> Result<Vec<Track>, DataError> {
    parse_raw(&path.display().to_string(), &read_text(path)?)
}

/// Parse the text of an ATC 1 Hz processed CSV.
pub fn parse_1hz(file: &str, text: &str) -> Result<Vec<Track>, DataError> {
    read_tracks(file, text, Format::Atc1Hz, &HZ_COLUMNS, split_fields, |v| {
        (v[0], v[2], v[3])
    })
}

/// Load an ATC 1 Hz processed CSV.
pub fn load_1hz(path: &Path) -> Result<Vec<Track>, DataError> {
    parse_1hz(&path.display().to_string(), &read_text(path)?)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::Fixture;
    use super::*;

    const RAW: &str = "1351040400.991,9551000,-22174,2548,1650,781,1.971,1.9\n\
                       1351040400.100,9551000,-22000,2500,1650,781,1.971,1.9\n\
                       1351040401.000,9551001,1000,-2000,1650,781,1.971,1.9\n";
    const HZ: &str = "1351040400.991,9551000,-22.174,2.548,0.781,1.971\n\
                      1351040401.971,9551000,-22.193,2.28,0.666,-2.09\n";

    #[test]
    fn raw_in_metres_sorted_by_time() {
        let t = parse_raw("raw.csv", RAW).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].id, "9551000");
        assert_eq!(t[0].points, vec![[-22.0, 2.5], [-22.174, 2.548]]);
        assert_eq!(t[0].times, vec![1351040400.1, 1351040400.991]);
        assert_eq!(t[1].points, vec![[1.0, -2.0]]);
    }

    #[test]
    fn hz_in_metres() {
        let fx = Fixture::new();
        let t = load_1hz(&fx.file("h.csv", HZ)).unwrap();
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].points[1], [-22.193, 2.28]);
    }

    fn err_hz(text: &str) -> DataError {
        parse_1hz("h.csv", text).unwrap_err()
    }

    #[test]
    fn malformed_files() {
        // Empty (or blank-only) file.
        assert_eq!(err_hz(""), DataError::EmptyFile { file: "h.csv".into() });
        assert!(matches!(err_hz("\n \n"), DataError::EmptyFile { .. }));
        // Last line cut off part-way.
        let e = err_hz(&format!("{HZ}1351040402.9,9551000,-22.1"));
        assert!(matches!(e, DataError::TruncatedLine { line: 3, .. }), "{e}");
        assert!(e.to_string().contains("h.csv: line 3"), "{e}");
        // Text in a number field.
        let e = err_hz("1351040400.991,9551000,-22.174,abc,0.781,1.971\n");
        assert_eq!(
            e,
            DataError::BadNumber {
                file: "h.csv".into(),
                line: 1,
                column: 4,
                field: "y",
                value: "abc".into()
            }
        );
        assert!(matches!(
            err_hz("1351040400.991,9551000,nan,1,0.781,1.971\n"),
            DataError::BadNumber { column: 3, .. }
        ));
        // Wrong column count in the middle of a file.
        let e = err_hz(&format!("{HZ}1351040402.9,9551000,-22.1,2.0,0.5\n{HZ}"));
        assert!(
            matches!(
                e,
                DataError::WrongColumnCount {
                    line: 3,
                    expected: 6,
                    found: 5,
                    ..
                }
            ),
            "{e}"
        );
        // Files of other formats.
        let e = err_hz(RAW);
        assert!(matches!(e, DataError::OtherFormat { line: 1, .. }), "{e}");
        assert!(e.to_string().contains("ATC raw"), "{e}");
        let e = err_hz("0.02,32001,3.638,5.071,0.0,0.0\n");
        assert!(e.to_string().contains("THÖR"), "{e}");
        let e = parse_raw("r.csv", HZ).unwrap_err();
        assert!(matches!(e, DataError::OtherFormat { .. }), "{e}");
        assert!(e.to_string().contains("ATC 1 Hz"), "{e}");
        let e = parse_raw("r.csv", "780\t1.0\t8.46\t3.59\n").unwrap_err();
        assert!(e.to_string().contains("ETH/UCY"), "{e}");
    }
}
