//! Round-trip and robustness tests for the VTK XML (.vtu) reader/writer.

use ridgesim::io::vtu::*;
use ridgesim::io::write_atomic;
use std::path::PathBuf;

/// A fresh, empty scratch directory for one test.
fn scratch_dir(test: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("vtu_io_{test}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// Awkward but exactly representable-on-round-trip values.
const TRICKY: [f64; 12] =
    [1e-300, -0.1, 1.0 / 3.0, -0.0, 5e-324, f64::MAX, f64::MIN_POSITIVE, 1e16, -123456789.12345679, 2.0 / 3.0e10, 0.1 + 0.2, 1e-5];

fn array(name: &str, components: usize, count: usize, seed: usize) -> DataArray {
    let values = (0..count * components).map(|i| TRICKY[(i + seed) % TRICKY.len()] * if i % 2 == 0 { 1.0 } else { -7.0 }).collect();
    DataArray { name: name.to_string(), components, values }
}

/// Two triangles sharing an edge, with data of 1, 2, 3 and 9 components.
fn sample_mesh() -> VtuMesh {
    let mut mesh = VtuMesh {
        points: vec![[0.0, 0.0, 0.0], [1.0, -0.1, 1e-300], [1.0 / 3.0, 1.0, -0.0], [-5e-324, 2.5, f64::MAX]],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    };
    for (k, comps) in [1, 2, 3, 9].into_iter().enumerate() {
        mesh.point_data.push(array(&format!("p{comps}"), comps, 4, k));
        mesh.cell_data.push(array(&format!("c{comps}"), comps, 2, k + 5));
    }
    mesh.point_data.push(array("name with \"quotes\" & <tags>", 1, 4, 3));
    mesh.metadata = vec![
        (
            "config".to_string(),
            "{\n  \"name\": \"a--b -->\",\n  \"load\": \"100%\",\n  \"path\": \"C:\\\\x\",\r\n  \"t\": \"\ttab\", \"%41\": \"-\"\n}"
                .to_string(),
        ),
        ("version".to_string(), "0.1.0-dev".to_string()),
        ("".to_string(), "".to_string()),
        ("key = with spaces".to_string(), "  padded value  ".to_string()),
        ("unicode π".to_string(), "≈ 3.14 — ü ✓".to_string()),
        ("version".to_string(), "duplicate keys keep order".to_string()),
    ];
    mesh
}

/// Equality including the sign of zero (assert_eq treats -0.0 == 0.0).
fn assert_bit_equal(a: &VtuMesh, b: &VtuMesh) {
    assert_eq!(a, b);
    let bits = |m: &VtuMesh| -> Vec<u64> {
        m.points
            .iter()
            .flatten()
            .chain(m.point_data.iter().flat_map(|d| &d.values))
            .chain(m.cell_data.iter().flat_map(|d| &d.values))
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(a), bits(b));
}

fn parse_err(text: &str) -> String {
    match parse(text, "mesh.vtu") {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with("mesh.vtu: "), "message must name the file: {msg}");
            assert!(!msg.contains('\n'), "message must be one line: {msg}");
            msg
        }
    }
}

/// A ParaView-style ASCII file with replaceable parts.
fn paraview_file(points: &str, conn: &str, offsets: &str, types: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <!--This file was created by some tool-->
  <UnstructuredGrid>
    <FieldData>
      <DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii" RangeMin="0" RangeMax="0">
        0
      </DataArray>
    </FieldData>
    <Piece NumberOfPoints="4"                    NumberOfCells="2"                   >
      <PointData Scalars='height'>
        <DataArray format='ascii' Name='height' type='Float32' RangeMin="0" RangeMax="1">
          0 0.5 1 0.25
        </DataArray>
        <DataArray type="Float32" Name="Normals" NumberOfComponents="3" format="ascii">
          0 0 1 0 0 1
          0 0 1 0 0 1
        </DataArray>
      </PointData>
      <CellData>
        <DataArray type="Int32" Name="material" format="ascii" RangeMin="1" RangeMax="2">
          1 2
        </DataArray>
      </CellData>
      <Points>
        <DataArray type="Float32" Name="Points" NumberOfComponents="3" format="ascii" RangeMin="0" RangeMax="1.4142135624">
          <InformationKey name="L2_NORM_RANGE" location="vtkDataArray" length="2">
            <Value index="0">
              0
            </Value>
            <Value index="1">
              1.4142135624
            </Value>
          </InformationKey>
          {points}
        </DataArray>
      </Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii" RangeMin="0" RangeMax="3">
          {conn}
        </DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii" RangeMin="3" RangeMax="6">
          {offsets}
        </DataArray>
        <DataArray type="UInt8" Name="types" format="ascii" RangeMin="5" RangeMax="5">
          {types}
        </DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"#
    )
}

const GOOD_POINTS: &str = "0 0 0 1 0 0\n          1 1 0 0 1 0";

#[test]
fn round_trip_is_exact() {
    let dir = scratch_dir("round_trip");
    let path = dir.join("mesh.vtu");
    let mesh = sample_mesh();
    write_vtu(&path, &mesh).expect("write");
    let back = read_vtu(&path).expect("read");
    assert_bit_equal(&mesh, &back);

    // The string API agrees with the file API; the default is compressed binary.
    assert_eq!(std::fs::read_to_string(&path).unwrap(), to_string_as(&mesh, VtuFormat::Binary));
    assert!(std::fs::read_to_string(&path).unwrap().contains(r#"compressor="vtkZLibDataCompressor""#));
    let text = to_string(&mesh);
    write_vtu_as(&path, &mesh, VtuFormat::Ascii).expect("write ascii");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    assert_bit_equal(&mesh, &parse(&text, "mesh.vtu").expect("parse"));
    assert_bit_equal(&mesh, &read_vtu(&path).expect("read ascii"));

    // Comments stay well-formed XML: no "--" inside, one line each.
    for line in text.lines().filter(|l| l.starts_with("<!--")) {
        let body = &line[4..line.len() - 3];
        assert!(line.ends_with("-->") && !body.contains("--"), "{line}");
    }
    assert_eq!(back.point_array("p9").map(|a| a.components), Some(9));
    assert_eq!(back.cell_array("c2").map(|a| a.values.len()), Some(4));
    assert!(back.point_array("missing").is_none());

    // An empty mesh round-trips too.
    let empty = VtuMesh::default();
    assert_eq!(parse(&to_string(&empty), "e.vtu").expect("empty"), empty);
}

#[test]
fn reads_paraview_style_file() {
    let text = paraview_file(GOOD_POINTS, "0 1 2 0 2 3", "3 6", "5 5");
    let mesh = parse(&text, "pv.vtu").expect("parse ParaView file");
    assert_eq!(mesh.points[2], [1.0, 1.0, 0.0]);
    assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    let height = mesh.point_array("height").expect("height");
    assert_eq!((height.components, height.values.len()), (1, 4));
    assert_eq!(mesh.point_array("Normals").map(|a| a.components), Some(3));
    assert_eq!(mesh.cell_array("material").map(|a| a.values.clone()), Some(vec![1.0, 2.0]));
    assert!(mesh.metadata.is_empty());

    // Int32 cell arrays, CRLF line endings, offsets with a leading 0.
    let text = paraview_file(GOOD_POINTS, "0 1 2 0 2 3", "0 3 6", "5 5").replace("Int64", "Int32").replace('\n', "\r\n");
    assert_eq!(parse(&text, "pv.vtu").expect("variant").triangles.len(), 2);
}

#[test]
fn every_truncation_is_an_error() {
    let text = to_string(&sample_mesh());
    let end = text.trim_end().len();
    let mut saw_piece_message = false;
    for cut in (0..end).filter(|&c| text.is_char_boundary(c)) {
        let msg = parse_err(&text[..cut]);
        saw_piece_message |= msg.contains("truncated file: <Piece> has no closing tag");
    }
    assert!(saw_piece_message);

    // Through the file API as well.
    let dir = scratch_dir("truncated");
    let path = dir.join("half.vtu");
    std::fs::write(&path, &text[..text.len() / 2]).unwrap();
    let err = read_vtu(&path).expect_err("truncated file must fail");
    assert!(err.to_string().contains("truncated file"), "{err}");
}

#[test]
fn unknown_formats_and_compressors_are_rejected() {
    let text = paraview_file("AAAAAAAAAAA=", "0 1 2 0 2 3", "3 6", "5 5")
        .replace(r#"NumberOfComponents="3" format="ascii" RangeMin="0""#, r#"NumberOfComponents="3" format="hex" RangeMin="0""#);
    let msg = parse_err(&text);
    assert!(msg.contains("only ascii, binary and appended are supported"), "{msg}");
    let text = to_string_as(&sample_mesh(), VtuFormat::Binary).replace("vtkZLibDataCompressor", "vtkLZ4DataCompressor");
    assert!(parse_err(&text).contains("only vtkZLibDataCompressor"));

    // Appended raw data that is too short for its header, through the file API.
    let dir = scratch_dir("appended");
    let path = dir.join("appended.vtu");
    let mut bytes = br#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <UnstructuredGrid>
    <Piece NumberOfPoints="1" NumberOfCells="0">
      <Points>
        <DataArray type="Float64" NumberOfComponents="3" format="appended" offset="0"/>
      </Points>
    </Piece>
  </UnstructuredGrid>
  <AppendedData encoding="raw">
   _"#
    .to_vec();
    let header = bytes.len();
    bytes.extend_from_slice(&[0xff, 0x3c, 0x00, 0xfe, 0x2f, 0x3e]);
    bytes.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    std::fs::write(&path, &bytes).unwrap();
    let err = read_vtu(&path).expect_err("bad appended data must fail").to_string();
    assert!(err.contains("binary header claims"), "{err}");
    assert!(err.starts_with(&path.display().to_string()), "{err}");
    // The same with a good header: 24 bytes, three Float64.
    bytes.truncate(header);
    bytes.extend_from_slice(&24u64.to_le_bytes());
    for v in [1.5f64, -2.0, 1e-300] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    bytes.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    std::fs::write(&path, &bytes).unwrap();
    assert_eq!(read_vtu(&path).expect("raw appended").points, vec![[1.5, -2.0, 1e-300]]);
}

/// Fixtures written by meshio and VTK (scripts/make_fixtures.py): the same two-triangle mesh
/// with a point field `height` (Float64), a cell field `material` (Int32) and a 3-component
/// point field `velocity` (Float32), in each binary layout.
#[test]
fn reads_meshio_and_vtk_binary_appended_and_compressed_files() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).expect("tests/fixtures") {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("vtu") {
            continue;
        }
        let m = read_vtu(&path).unwrap_or_else(|e| panic!("{e}"));
        let name = path.display();
        assert_eq!(m.points.len(), 4, "{name}");
        assert_eq!(m.points[2], [1.0, 1.0, 0.5], "{name}");
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]], "{name}");
        assert_eq!(m.point_array("height").map(|a| a.values.clone()), Some(vec![0.0, 0.25, -1.0 / 3.0, 1e-300]), "{name}");
        assert_eq!(m.cell_array("material").map(|a| a.values.clone()), Some(vec![7.0, -2.0]), "{name}");
        let v = m.point_array("velocity").unwrap_or_else(|| panic!("{name}: velocity"));
        assert_eq!((v.components, v.values[4], v.values[11]), (3, 0.5, -4.0), "{name}");
        seen += 1;
    }
    assert!(seen >= 3, "expected at least 3 fixtures in {}", dir.display());
}

#[test]
fn every_binary_truncation_is_an_error_and_never_panics() {
    let text = to_string_as(&sample_mesh(), VtuFormat::Binary);
    let end = text.trim_end().len();
    for cut in (0..end).step_by(7).filter(|&c| text.is_char_boundary(c)) {
        parse_err(&text[..cut]);
    }
    // Corrupt base64 or compressed bytes: errors, not panics.
    let start = text.find("format=\"binary\">").unwrap() + 30;
    for i in start..start + 120 {
        for c in ['A', '=', '#', '/'] {
            let mut t = text.clone().into_bytes();
            t[i] = c as u8;
            let _ = parse_bytes(&t, "m.vtu");
        }
    }
}

#[test]
fn metadata_survives_without_comments_in_field_data() {
    let mesh = sample_mesh();
    for format in [VtuFormat::Binary, VtuFormat::Ascii] {
        let text = to_string_as(&mesh, format);
        let stripped: String = text.lines().filter(|l| !l.starts_with("<!--")).map(|l| format!("{l}\n")).collect();
        let back = parse(&stripped, "m.vtu").expect("parse");
        assert_eq!(back.metadata, mesh.metadata, "{format:?}");
    }
}

#[test]
fn inputs_that_are_not_regular_files_are_refused_unread() {
    for path in ["/dev/zero", "/dev/null", "/tmp"] {
        let err = read_vtu(std::path::Path::new(path)).expect_err(path).to_string();
        assert!(err.contains("not a regular file"), "{err}");
    }
}

#[test]
fn out_of_range_index_is_rejected() {
    let msg = parse_err(&paraview_file(GOOD_POINTS, "0 1 2 0 2 7", "3 6", "5 5"));
    assert!(msg.contains("references point 7"), "{msg}");

    // The writer refuses too, and writes nothing.
    let dir = scratch_dir("bad_index");
    let path = dir.join("bad.vtu");
    let mut mesh = sample_mesh();
    mesh.triangles[1][2] = 4;
    let err = write_vtu(&path, &mesh).expect_err("bad index must fail");
    assert!(matches!(err, VtuError::Parse { .. }), "{err}");
    assert!(err.to_string().contains("references point 4"), "{err}");
    assert!(!path.exists());
}

#[test]
fn non_triangle_cells_are_rejected() {
    let msg = parse_err(&paraview_file(GOOD_POINTS, "0 1 2 3", "4", "9").replace(r#"NumberOfCells="2""#, r#"NumberOfCells="1""#));
    assert!(msg.contains("cell type 9 (quad)"), "{msg}");
    let msg = parse_err(&paraview_file(GOOD_POINTS, "0 1 2 0 2 3", "3 6", "5 10"));
    assert!(msg.contains("cell 1 has VTK cell type 10 (tetra)"), "{msg}");
}

#[test]
fn non_finite_coordinates_are_rejected() {
    for bad in ["nan", "NaN", "inf", "-inf"] {
        let points = GOOD_POINTS.replacen("1 0 0", &format!("1 {bad} 0"), 1);
        let msg = parse_err(&paraview_file(&points, "0 1 2 0 2 3", "3 6", "5 5"));
        assert!(msg.contains("point 1 has a non-finite coordinate"), "{msg}");
    }
    let dir = scratch_dir("nan_write");
    let mut mesh = sample_mesh();
    mesh.points[3][0] = f64::NAN;
    assert!(write_vtu(&dir.join("nan.vtu"), &mesh).is_err());
}

#[test]
fn malformed_content_is_rejected() {
    let good = paraview_file(GOOD_POINTS, "0 1 2 0 2 3", "3 6", "5 5");
    let cases: Vec<(String, &str)> = vec![
        (String::new(), "no XML root element"),
        ("not xml at all".to_string(), "unexpected text"),
        (paraview_file("0 0 0 1 0 0 1 1 0", "0 1 2 0 2 3", "3 6", "5 5"), "Points has 9 values, expected 12"),
        (paraview_file("0 0 0 1 zero 0 1 1 0 0 1 0", "0 1 2 0 2 3", "3 6", "5 5"), "invalid number 'zero'"),
        (paraview_file(GOOD_POINTS, "0 1 2 0 2 -3", "3 6", "5 5"), "negative value '-3'"),
        (paraview_file(GOOD_POINTS, "0 1 2 0 2 3", "3 6", "5"), "'types' has 1 values, expected 2"),
        (paraview_file(GOOD_POINTS, "0 1 2 0 2 3", "3 5", "5 5"), "do not describe 3 vertices"),
        (
            good.replace("0 0 1 0 0 1\n          0 0 1 0 0 1", "0 0 1 0 0 1"),
            "point data 'Normals' has 6 values, expected 12 (4 points x 3 components)",
        ),
        (
            good.replace(r#"Name="Normals" NumberOfComponents="3""#, r#"Name="Normals" NumberOfComponents="2""#),
            "point data 'Normals' has 12 values, expected 8",
        ),
        (
            good.replace(&good[good.find("      <Points>").unwrap()..good.find("      <Cells>").unwrap()], ""),
            "<Piece> has no <Points> element",
        ),
        (good.replace(r#"NumberOfPoints="4""#, r#"NumberOfPoints="four""#), "invalid NumberOfPoints"),
        (good.replace("</Cells>", "</Cell>"), "does not match <Cells>"),
        (good.replace("UnstructuredGrid\" version", "PolyData\" version"), "only UnstructuredGrid is supported"),
        (good.replace("RangeMin=\"1\"", "RangeMin=\"&bogus;\""), "unknown entity reference"),
    ];
    for (text, expected) in cases {
        let msg = parse_err(&text);
        assert!(msg.contains(expected), "expected '{expected}' in: {msg}");
    }
}

#[test]
fn write_validates_data_lengths() {
    let dir = scratch_dir("validate");
    let mut mesh = sample_mesh();
    mesh.point_data[1].values.pop();
    let err = write_vtu(&dir.join("m.vtu"), &mesh).expect_err("short array");
    assert!(err.to_string().contains("point data 'p2' has 7 values, expected 8 (4 points x 2 components)"), "{err}");
    let mut mesh = sample_mesh();
    mesh.cell_data[0].components = 0;
    assert!(write_vtu(&dir.join("m.vtu"), &mesh).is_err());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

#[test]
fn write_atomic_leaves_no_temp_file() {
    let dir = scratch_dir("atomic");
    let path = dir.join("nested/deeper/out.txt");
    write_atomic(&path, b"first").expect("write into missing directory");
    write_atomic(&path, b"second").expect("overwrite");
    assert_eq!(std::fs::read(&path).unwrap(), b"second");
    let names: Vec<String> =
        std::fs::read_dir(path.parent().unwrap()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names, vec!["out.txt".to_string()]);

    // write_vtu goes through write_atomic as well.
    write_vtu(&dir.join("m.vtu"), &sample_mesh()).expect("write");
    let leftovers = std::fs::read_dir(&dir)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().contains(ridgesim::io::TEMP_TAG))
        .count();
    assert_eq!(leftovers, 0);

    // A missing file is an Io error that names the file.
    let err = read_vtu(&dir.join("absent.vtu")).expect_err("missing");
    assert!(matches!(err, VtuError::Io { .. }) && err.to_string().contains("absent.vtu"), "{err}");
}

#[test]
fn random_corruption_never_panics() {
    // Deterministic pseudo-random single-character edits of a valid file;
    // each must parse or fail cleanly (a panic fails the test).
    let text = to_string(&sample_mesh());
    let chars: Vec<char> = text.chars().collect();
    let alphabet: Vec<char> = "<>/=\"' &;#x-!?[]0123456789.eE+\nabcPointsDataArray\u{e9}".chars().collect();
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = |n: usize| {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 33) as usize) % n
    };
    for _ in 0..3000 {
        let mut edited = chars.clone();
        for _ in 0..1 + next(3) {
            let at = next(edited.len());
            match next(3) {
                0 => edited[at] = alphabet[next(alphabet.len())],
                1 => edited.insert(at, alphabet[next(alphabet.len())]),
                _ => {
                    edited.remove(at);
                }
            }
        }
        let edited: String = edited.into_iter().collect();
        if let Err(e) = parse(&edited, "mesh.vtu") {
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }
}

#[test]
fn state_vtu_has_every_field_and_round_trips() {
    use ridgesim::io::state::{SheetFromVtuError, sheet_from_vtu, state_vtu, write_state_vtu};
    let config = ridgesim::config::RidgeConfig { lambda: 1e-2, resolution: 1, ..Default::default() };
    let ridge = config.build().expect("ridge");
    let sheet = &ridge.model.sheet();
    let q: Vec<f64> = (0..sheet.n_dofs).map(|i| 1e-3 * (i as f64).sin()).collect();
    let summary = serde_json::json!({ "lambda": 1e-2, "note": "a -- b" });
    let vtu = state_vtu(&ridge, &q, &summary);

    let (n, t) = (sheet.n_nodes(), sheet.mesh.triangles.len());
    assert_eq!(vtu.points.len(), n);
    assert_eq!(vtu.triangles.len(), t);
    for (name, comps) in [("material", 2), ("dofs", 1), ("displacement", 3)] {
        let a = vtu.point_array(name).unwrap_or_else(|| panic!("point field {name}"));
        assert_eq!((a.components, a.values.len()), (comps, comps * n), "{name}");
    }
    for (name, comps) in [
        ("area", 1),
        ("fit_condition", 1),
        ("bending_density", 1),
        ("stretching_density", 1),
        ("energy_density", 1),
        ("strain", 3),
        ("curvature", 3),
    ] {
        let a = vtu.cell_array(name).unwrap_or_else(|| panic!("cell field {name}"));
        assert_eq!((a.components, a.values.len()), (comps, comps * t), "{name}");
    }
    // The fields mean what they say.
    let x = sheet.positions(&q);
    let u = &vtu.point_array("displacement").unwrap().values;
    for i in 0..n {
        assert_eq!(vtu.points[i], x[i]);
        for k in 0..3 {
            assert_eq!(u[3 * i + k], x[i][k] - sheet.x0[i][k]);
        }
    }
    let (b, s, e) = (
        vtu.cell_array("bending_density").unwrap(),
        vtu.cell_array("stretching_density").unwrap(),
        vtu.cell_array("energy_density").unwrap(),
    );
    assert!((0..t).all(|i| e.values[i] == b.values[i] + s.values[i]));
    assert!(s.values.iter().any(|&v| v > 0.0), "a displaced state stretches");
    let meta: serde_json::Value = serde_json::from_str(&vtu.metadata[0].1).unwrap();
    assert_eq!((vtu.metadata[0].0.as_str(), &meta), ("summary", &summary));

    // Through the text format and back, bit for bit; and through a file.
    assert_eq!(parse(&to_string(&vtu), "state").expect("parse"), vtu);
    let path = scratch_dir("state").join("sheet.vtu");
    write_state_vtu(&path, &ridge, &q, &summary).expect("write");
    assert_eq!(read_vtu(&path).expect("read"), vtu);

    // The sheet read back has the same material mesh and starts at the written positions.
    let back = sheet_from_vtu(&vtu).expect("sheet");
    assert_eq!(back.mesh.material, sheet.mesh.material);
    assert_eq!(back.mesh.triangles, sheet.mesh.triangles);
    assert_eq!(back.x0, x);

    let mut bad = vtu.clone();
    bad.point_data.retain(|a| a.name != "material");
    assert_eq!(sheet_from_vtu(&bad).err(), Some(SheetFromVtuError::NoMaterial));
    let mut bad = vtu.clone();
    bad.point_data[0].values[7] = f64::NAN;
    assert_eq!(sheet_from_vtu(&bad).err(), Some(SheetFromVtuError::NonFiniteMaterial { point: 3 }));
}

/// A binary `.vtu` (zlib, UInt64 headers) declaring `n_points` points whose one points array has
/// the compressed header `header` and data `blocks`, and one triangle; `extra` goes into PointData.
fn claimed_vtu(n_points: u64, header: &[u64], blocks: &[u8], extra: &str) -> String {
    use base64::Engine;
    let b64 = base64::engine::general_purpose::STANDARD;
    let h: Vec<u8> = header.iter().flat_map(|w| w.to_le_bytes()).collect();
    format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">\n<UnstructuredGrid><Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"1\">\n<PointData>{extra}</PointData>\n<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"binary\">{}{}</DataArray></Points>\n<Cells><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">0 1 2</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">3</DataArray><DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">5</DataArray></Cells>\n</Piece></UnstructuredGrid></VTKFile>\n",
        b64.encode(h),
        b64.encode(blocks)
    )
}

fn zeros_compressed(n: usize) -> Vec<u8> {
    use std::io::Write;
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    z.write_all(&vec![0u8; n]).unwrap();
    z.finish().unwrap()
}

#[test]
fn claimed_counts_and_zlib_bombs_are_refused_before_they_are_decoded() {
    // Issue 32: a 654-byte file claiming 10¹² points and an 8 TB zlib block aborted on
    // allocation; now the claim is refused from the attribute.
    let tiny = zeros_compressed(1000);
    let text = claimed_vtu(1_000_000_000_000, &[1, 8 << 40, 0, tiny.len() as u64], &tiny, "");
    let e = parse_bytes(text.as_bytes(), "claim.vtu").unwrap_err().to_string();
    assert!(e.contains("NumberOfPoints") && e.contains(&MAX_POINTS.to_string()), "{e}");
    // A component count past the bound, likewise.
    let three = zeros_compressed(72);
    let extra = "<DataArray Name=\"f\" type=\"Float64\" NumberOfComponents=\"1000000000\" format=\"ascii\">0</DataArray>";
    let text = claimed_vtu(3, &[1, 72, 0, three.len() as u64], &three, extra);
    let e = parse_bytes(text.as_bytes(), "comps.vtu").unwrap_err().to_string();
    assert!(e.contains("NumberOfComponents") && e.contains(&MAX_COMPONENTS.to_string()), "{e}");
    // A zlib bomb within the counts: 40,000 points of zeros (960 kB from ~1 kB) decode within
    // a budget of 1 MB, but not within 100 kB — refused from its header, before decompressing.
    let n = 40_000usize;
    let bomb = zeros_compressed(24 * n);
    let text = claimed_vtu(n as u64, &[1, 24 * n as u64, 0, bomb.len() as u64], &bomb, "");
    assert!(text.len() < 4000, "{}", text.len());
    let limits = |bytes| ReadLimits { max_decoded_bytes: bytes, ..Default::default() };
    let ok = parse_bytes_with(text.as_bytes(), "bomb.vtu", limits(1_000_000)).unwrap();
    assert_eq!(ok.points.len(), n);
    let e = parse_bytes_with(text.as_bytes(), "bomb.vtu", limits(100_000)).unwrap_err().to_string();
    assert!(e.contains("more than the 100000 expected") && e.contains("decode to at most 100000 bytes together"), "{e}");
    // The budget counts every array of the file together: a second array of the same size does
    // not fit in what the first left.
    let field = format!(
        "<DataArray Name=\"f\" type=\"Float64\" NumberOfComponents=\"3\" format=\"binary\">{}</DataArray>",
        &claimed_vtu(n as u64, &[1, 24 * n as u64, 0, bomb.len() as u64], &bomb, "")
            .split("format=\"binary\">")
            .nth(1)
            .unwrap()
            .split('<')
            .next()
            .unwrap()
    );
    let text = claimed_vtu(n as u64, &[1, 24 * n as u64, 0, bomb.len() as u64], &bomb, &field);
    assert!(parse_bytes_with(text.as_bytes(), "two.vtu", limits(2_000_000)).is_ok());
    let e = parse_bytes_with(text.as_bytes(), "two.vtu", limits(1_500_000)).unwrap_err().to_string();
    assert!(e.contains("decode to at most 1500000 bytes together"), "{e}");
    // The defaults are the documented constants.
    let d = ReadLimits::default();
    assert_eq!(
        (d.max_points, d.max_cells, d.max_components, d.max_decoded_bytes),
        (MAX_POINTS, MAX_CELLS, MAX_COMPONENTS, MAX_DECODED_BYTES)
    );
}
