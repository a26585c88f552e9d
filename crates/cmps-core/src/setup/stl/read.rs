//! Reading an STL file (ASCII or binary, with `stl_io`) into a triangle mesh whose vertices are
//! shared: triangle soup welded where coordinates are equal, as STL writers write them.

use std::collections::HashMap;
use std::io::Cursor;

use nalgebra::Vector3;

/// Bytes of a binary STL: an 80-byte header, a 4-byte triangle count, 50 bytes per triangle.
const BINARY_HEADER: usize = 84;
const BINARY_TRIANGLE: usize = 50;

/// The vertices (in the file's units) and triangles (indices into them, in the file's order and
/// orientation) of an STL file.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Vector3<f64>>,
    pub triangles: Vec<[usize; 3]>,
}

/// Reads the STL file at `path`. The format is told by the size, which a binary file states
/// (84 + 50 × its triangle count), rather than by a leading `solid`, which some binary writers
/// put in their header too; an ASCII file must start with `solid`. An ASCII file may hold
/// several solids (`solid … endsolid` blocks, one after another): their triangles are read
/// together, as one mesh. The facet normals of the file are not read (in ASCII they may be
/// anything, `nan` too): a triangle's orientation is its vertex order (right-hand rule), as the
/// format defines it. The error says what is wrong, in words for the case's author.
pub fn read(path: &std::path::Path) -> Result<Mesh, String> {
    let mut bytes = std::fs::read(path).map_err(|e| format!("cannot read the STL file: {e}"))?;
    let binary_count = (bytes.len() >= BINARY_HEADER)
        .then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize)
        .filter(|&n| n.checked_mul(BINARY_TRIANGLE).and_then(|b| b.checked_add(BINARY_HEADER)) == Some(bytes.len()));
    let (format, bytes) = if binary_count.is_some() {
        // stl_io takes a header starting with "solid " for ASCII: blank it (a header is free text).
        bytes[..5].fill(b' ');
        ("binary", bytes)
    } else if bytes.starts_with(b"solid") {
        ("ASCII", one_solid(&String::from_utf8_lossy(&bytes)).into_bytes())
    } else {
        return Err(format!(
            "is not an STL file: an ASCII one starts with `solid`, and a binary one has 84 + 50 × (its triangle count) bytes, but these {} bytes start with {:?}",
            bytes.len(),
            String::from_utf8_lossy(&bytes[..bytes.len().min(16)])
        ));
    };
    let invalid = |e: std::io::Error| format!("is not a valid {format} STL file: {e}");
    let mut cursor = Cursor::new(bytes);
    let reader = stl_io::create_stl_reader(&mut cursor).map_err(invalid)?;
    let mut mesh = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    let mut index_of: HashMap<[u32; 3], usize> = HashMap::new();
    for (n, triangle) in reader.enumerate() {
        let triangle = triangle.map_err(invalid)?;
        let mut indices = [0; 3];
        for (corner, vertex) in triangle.vertices.iter().enumerate() {
            if vertex.0.iter().any(|x| !x.is_finite()) {
                return Err(format!("triangle {n} has a vertex that is not finite: {:?}", vertex.0));
            }
            // −0 and +0 are one coordinate (adding 0 turns −0 into +0).
            let key = vertex.0.map(|x| (x + 0.0).to_bits());
            indices[corner] = *index_of.entry(key).or_insert_with(|| {
                mesh.vertices.push(Vector3::from_fn(|k, _| f64::from(vertex.0[k])));
                mesh.vertices.len() - 1
            });
        }
        mesh.triangles.push(indices);
    }
    Ok(mesh)
}

/// The text of an ASCII STL file as the one solid that `stl_io` reads, which stops at the first
/// `endsolid` and takes only finite numbers, in the facet normals too. The first line (the file
/// starts with `solid`) becomes `solid cmps` (stl_io wants `solid ` with a space, but a name is
/// optional); an `endsolid` followed by another `solid` line is dropped with that line, so that
/// the blocks run on as one; every `facet normal x y z` becomes `facet normal 0 0 0`. Text after
/// the last `endsolid` is ignored, as `stl_io` ignores it; a file without an `endsolid` is left
/// without one, for `stl_io` to report it cut short. Every other line is passed on as it is, for
/// `stl_io` to parse and report.
fn one_solid(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    out.push_str("solid cmps\n");
    // After an `endsolid`: whether another `solid` follows decides.
    let mut ended = false;
    for line in text.lines().skip(1) {
        let tokens: Vec<&str> = line.split_whitespace().collect();
        match tokens.as_slice() {
            [] => {}
            ["solid", ..] if ended => ended = false,
            _ if ended => break,
            ["endsolid", ..] => ended = true,
            ["facet", "normal", _, _, _] => out.push_str("facet normal 0 0 0\n"),
            _ => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    if ended {
        out.push_str("endsolid\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::temp_file::TempFile;
    use super::*;

    /// Two triangles sharing the edge (0,0,0)–(1,0,0), in ASCII text with a nameless `solid`.
    const ASCII: &str = "solid\n\
        facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\n\
        facet normal 0 0 -1\n outer loop\n  vertex 1 0 0\n  vertex -0 0 0\n  vertex 0 -1 0\n endloop\nendfacet\n\
        endsolid\n";

    /// Reads `bytes` from a temporary file named `name`.
    fn read_bytes(name: &str, bytes: impl AsRef<[u8]>) -> Result<Mesh, String> {
        read(TempFile::new(name, bytes).path())
    }

    #[test]
    fn ascii_and_binary_give_the_same_welded_mesh() {
        let ascii = read_bytes("a.stl", ASCII).unwrap();
        assert_eq!(ascii.vertices.len(), 4, "the shared edge's vertices are welded, −0 with +0");
        assert_eq!(ascii.triangles, vec![[0, 1, 2], [1, 0, 3]]);
        // The same triangles in binary, with a header that starts with "solid " as some writers do.
        let triangles: Vec<stl_io::Triangle> = ascii
            .triangles
            .iter()
            .map(|t| stl_io::Triangle {
                normal: stl_io::Normal::new([0.0; 3]),
                vertices: t.map(|v| stl_io::Vertex::new(std::array::from_fn(|k| ascii.vertices[v][k] as f32))),
            })
            .collect();
        let mut bytes = Vec::new();
        stl_io::write_stl(&mut bytes, triangles.iter()).unwrap();
        assert_eq!(read_bytes("b.stl", &bytes).unwrap(), ascii);
        // A binary file cut short is neither format.
        let error = read_bytes("c.stl", &bytes[..bytes.len() - 1]).unwrap_err();
        assert!(error.contains("is not an STL file"), "{error}");
        bytes[..6].copy_from_slice(b"solid ");
        assert_eq!(read_bytes("d.stl", &bytes).unwrap(), ascii);
        let error = read_bytes("e.stl", &bytes[..bytes.len() - 1]).unwrap_err();
        assert!(error.contains("is not a valid ASCII STL file"), "{error}");
    }

    /// An ASCII file of two solids, with names and a blank line between them, gives the mesh of
    /// one solid holding both triangles (stl_io alone stops at the first `endsolid`), and text
    /// after the last `endsolid` is ignored; a file whose last solid has no `endsolid` is cut
    /// short.
    #[test]
    fn every_solid_of_an_ascii_file_is_read() {
        let one = read_bytes("one.stl", ASCII).unwrap();
        let two = ASCII.replacen("endfacet\n", "endfacet\nendsolid first\n\nsolid second\n", 1) + "written by a test\n";
        assert_eq!(two.matches("endsolid").count(), 2, "{two}");
        assert_eq!(read_bytes("two.stl", &two).unwrap(), one);
        let error = read_bytes("cut.stl", ASCII.replace("endsolid\n", "")).unwrap_err();
        assert!(error.contains("is not a valid ASCII STL file"), "{error}");
        let error = read_bytes("cut2.stl", two.replace("endsolid\nwritten by a test\n", "")).unwrap_err();
        assert!(error.contains("is not a valid ASCII STL file"), "{error}");
    }

    /// The facet normals are not read: `nan`, `-nan`, `inf` and MSVC's `1.#QNAN`, which stl_io
    /// alone refuses, give the mesh of any other normal.
    #[test]
    fn facet_normals_that_are_not_numbers_are_ignored() {
        let one = read_bytes("normal.stl", ASCII).unwrap();
        let nan = ASCII.replace("facet normal 0 0 1", "facet normal nan -nan inf").replace("facet normal 0 0 -1", "facet  normal -1.#IND 1.#QNAN -inf");
        assert_eq!(read_bytes("nan.stl", nan).unwrap(), one);
    }

    #[test]
    fn unreadable_and_malformed_files_say_why() {
        let error = read(std::path::Path::new("/nonexistent/mesh.stl")).unwrap_err();
        assert!(error.starts_with("cannot read the STL file"), "{error}");
        let error = read_bytes("f.stl", ASCII.replace("vertex 1 0 0\n  vertex 0 1", "vertex 1 0\n  vertex 0 1")).unwrap_err();
        assert!(error.contains("is not a valid ASCII STL file"), "{error}");
        let error = read_bytes("g.stl", b"schema_version = 1\n").unwrap_err();
        assert!(error.contains("is not an STL file") && error.contains("schema_version"), "{error}");
        let mut nan = Vec::new();
        let bad = stl_io::Triangle { normal: stl_io::Normal::new([0.0; 3]), vertices: [stl_io::Vertex::new([f32::NAN, 0.0, 0.0]); 3] };
        stl_io::write_stl(&mut nan, [bad].iter()).unwrap();
        let error = read_bytes("h.stl", &nan).unwrap_err();
        assert!(error.contains("triangle 0 has a vertex that is not finite"), "{error}");
        // In ASCII, stl_io refuses a vertex that is not finite itself.
        let error = read_bytes("i.stl", ASCII.replace("vertex 0 1 0", "vertex nan 1 0")).unwrap_err();
        assert!(error.contains("is not a valid ASCII STL file"), "{error}");
    }
}
