//! The two VTK XML files ParaView reads a time series from: PolyData pieces (`.vtp`) and
//! the collection (`.pvd`) that lists them by time. Arrays are written as ASCII with every
//! float in Rust's shortest round-trip form, so a reader gets back the logged f64 bits.
//!
//! Format: "VTK File Formats", VTK User's Guide (Kitware), section "XML File Formats"
//! (PolyData: Points, Verts, Lines; PointData arrays; the ParaView Data collection).

use std::fmt::Write as _;

/// The values of one point-data array.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// `components` f64 per point, point after point.
    Float64 {
        components: usize,
        data: Vec<f64>,
    },
    Int32(Vec<i32>),
    UInt32(Vec<u32>),
}

/// A named array with one tuple per point.
#[derive(Clone, Debug, PartialEq)]
pub struct DataArray {
    pub name: String,
    pub values: Values,
}

impl DataArray {
    pub fn scalars(name: &str, data: Vec<f64>) -> Self {
        DataArray {
            name: name.into(),
            values: Values::Float64 {
                components: 1,
                data,
            },
        }
    }

    pub fn vectors(name: &str, data: &[[f64; 3]]) -> Self {
        DataArray {
            name: name.into(),
            values: Values::Float64 {
                components: 3,
                data: data.iter().flatten().copied().collect(),
            },
        }
    }
}

/// The cells of a piece: a vertex per point (grains) or line segments between points
/// (an outline).
#[derive(Clone, Debug, PartialEq)]
pub enum Cells {
    Verts,
    Lines(Vec<[usize; 2]>),
}

/// One PolyData piece.
#[derive(Clone, Debug, PartialEq)]
pub struct PolyData {
    pub points: Vec<[f64; 3]>,
    pub cells: Cells,
    pub point_data: Vec<DataArray>,
    /// The array ParaView colours by when the file opens (`PointData Scalars`).
    pub active_scalars: Option<String>,
    /// The array ParaView's Glyph orients by (`PointData Vectors`).
    pub active_vectors: Option<String>,
}

/// One entry of a collection: a file shown at `time`.
#[derive(Clone, Debug, PartialEq)]
pub struct CollectionEntry {
    pub time: f64,
    /// Path relative to the `.pvd` file, with `/` separators.
    pub file: String,
}

fn join<T: std::fmt::Display>(values: impl Iterator<Item = T>) -> String {
    let mut s = String::new();
    for (i, v) in values.enumerate() {
        if i > 0 {
            s.push(' ');
        }
        let _ = write!(s, "{v}");
    }
    s
}

/// An f64 in the shortest form that reads back to the same bits (`{:e}`, no huge runs of
/// zeros for tiny or large values).
fn float(x: &f64) -> String {
    format!("{x:e}")
}

fn data_array(out: &mut String, a: &DataArray) {
    let (ty, comps, text) = match &a.values {
        Values::Float64 { components, data } => {
            ("Float64", *components, join(data.iter().map(float)))
        }
        Values::Int32(v) => ("Int32", 1, join(v.iter())),
        Values::UInt32(v) => ("UInt32", 1, join(v.iter())),
    };
    let _ = writeln!(
        out,
        "        <DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"{comps}\" format=\"ascii\">{text}</DataArray>",
        a.name
    );
}

fn cell_block(out: &mut String, tag: &str, connectivity: &[usize], offsets: &[usize]) {
    let _ = writeln!(out, "      <{tag}>");
    let _ = writeln!(
        out,
        "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">{}</DataArray>",
        join(connectivity.iter())
    );
    let _ = writeln!(
        out,
        "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">{}</DataArray>",
        join(offsets.iter())
    );
    let _ = writeln!(out, "      </{tag}>");
}

/// The `.vtp` document of `p`.
pub fn polydata(p: &PolyData) -> String {
    let n = p.points.len();
    let (verts, lines) = match &p.cells {
        Cells::Verts => (n, 0),
        Cells::Lines(l) => (0, l.len()),
    };
    let mut out = String::from("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n",
    );
    let _ = writeln!(
        out,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{verts}\" NumberOfLines=\"{lines}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    let mut attrs = String::new();
    for (key, name) in [
        ("Scalars", &p.active_scalars),
        ("Vectors", &p.active_vectors),
    ] {
        if let Some(name) = name {
            let _ = write!(attrs, " {key}=\"{name}\"");
        }
    }
    let _ = writeln!(out, "      <PointData{attrs}>");
    for a in &p.point_data {
        data_array(&mut out, a);
    }
    out.push_str("      </PointData>\n      <Points>\n");
    data_array(&mut out, &DataArray::vectors("Points", &p.points));
    out.push_str("      </Points>\n");
    match &p.cells {
        Cells::Verts => {
            let ids: Vec<usize> = (0..n).collect();
            let offsets: Vec<usize> = (1..=n).collect();
            cell_block(&mut out, "Verts", &ids, &offsets);
        }
        Cells::Lines(l) => {
            let ids: Vec<usize> = l.iter().flatten().copied().collect();
            let offsets: Vec<usize> = (1..=l.len()).map(|k| 2 * k).collect();
            cell_block(&mut out, "Lines", &ids, &offsets);
        }
    }
    out.push_str("    </Piece>\n  </PolyData>\n</VTKFile>\n");
    out
}

/// The `.pvd` document listing `entries`.
pub fn collection(entries: &[CollectionEntry]) -> String {
    let mut out = String::from("<?xml version=\"1.0\"?>\n");
    out.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for e in entries {
        let _ = writeln!(
            out,
            "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
            float(&e.time),
            e.file
        );
    }
    out.push_str("  </Collection>\n</VTKFile>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_piece_lists_its_points_arrays_and_cells() {
        let p = PolyData {
            points: vec![[0.1, 0.2, 0.3], [1.0, 2.0, 1e-300]],
            cells: Cells::Verts,
            point_data: vec![
                DataArray::scalars("radius", vec![0.005, 0.005]),
                DataArray {
                    name: "group".into(),
                    values: Values::Int32(vec![-1, 2]),
                },
            ],
            active_scalars: Some("group".into()),
            active_vectors: None,
        };
        let x = polydata(&p);
        assert!(
            x.contains("NumberOfPoints=\"2\" NumberOfVerts=\"2\""),
            "{x}"
        );
        assert!(x.contains("<PointData Scalars=\"group\">"), "{x}");
        assert!(x.contains(">1e-1 2e-1 3e-1 1e0 2e0 1e-300<"), "{x}");
        assert!(x.contains("Name=\"offsets\" format=\"ascii\">1 2<"), "{x}");
        assert!(x.contains(
            "type=\"Int32\" Name=\"group\" NumberOfComponents=\"1\" format=\"ascii\">-1 2<"
        ));
        let l = polydata(&PolyData {
            cells: Cells::Lines(vec![[0, 1]]),
            point_data: Vec::new(),
            active_scalars: None,
            ..p
        });
        assert!(l.contains("NumberOfVerts=\"0\" NumberOfLines=\"1\""), "{l}");
        assert!(l.contains("<PointData>"), "{l}");
    }

    #[test]
    fn floats_read_back_to_the_same_bits() {
        for x in [
            0.1,
            1.0 / 3.0,
            0.2238355199459202,
            -5e-324,
            1.7976931348623157e308,
        ] {
            assert_eq!(float(&x).parse::<f64>().unwrap().to_bits(), x.to_bits());
        }
    }

    #[test]
    fn a_collection_lists_each_file_at_its_time() {
        let c = collection(&[CollectionEntry {
            time: 5e-4,
            file: "impact-3/frame-0001.vtp".into(),
        }]);
        assert!(c.contains(
            "<DataSet timestep=\"5e-4\" group=\"\" part=\"0\" file=\"impact-3/frame-0001.vtp\"/>"
        ));
    }
}
