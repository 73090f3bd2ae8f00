//! Point and surface data for ParaView: particles as XML PolyData vertices (.vtp) with point
//! arrays, a ParaView collection (.pvd) of such files over time, and the pore surface as the
//! voxel faces between pore and solid (quads, coordinates in m). Written with vtkio, base64
//! inline and uncompressed (vtkio 0.6's zlib output does not read back; see vtk_field.rs).

use std::collections::HashMap;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataArray, DataSet, ElementType, IOBuffer, Piece,
    PolyDataPiece, Version, VertexNumbers, Vtk,
};

/// One named point array: `components` values per point.
pub struct PointArray {
    pub name: String,
    pub components: u32,
    pub values: Vec<f32>,
}

fn model(title: &str, piece: PolyDataPiece) -> Vtk {
    Vtk {
        version: Version::new((1, 0)),
        title: title.to_string(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::PolyData {
            meta: None,
            pieces: vec![Piece::Inline(Box::new(piece))],
        },
    }
}

/// Points (m) as vertices with point arrays.
pub fn points(title: &str, positions: &[[f64; 3]], arrays: Vec<PointArray>) -> Vtk {
    let n = positions.len() as u64;
    let point = arrays
        .into_iter()
        .map(|a| {
            Attribute::DataArray(DataArray {
                name: a.name,
                elem: if a.components == 3 {
                    ElementType::Vectors
                } else {
                    ElementType::Scalars {
                        num_comp: a.components,
                        lookup_table: None,
                    }
                },
                data: IOBuffer::F32(a.values),
            })
        })
        .collect();
    model(
        title,
        PolyDataPiece {
            points: IOBuffer::F64(positions.iter().flatten().copied().collect()),
            verts: Some(VertexNumbers::XML {
                connectivity: (0..n).collect(),
                offsets: (1..=n).collect(),
            }),
            lines: None,
            polys: None,
            strips: None,
            data: Attributes {
                point,
                cell: Vec::new(),
            },
        },
    )
}

/// The faces between pore and solid voxels of a `dims` grid (x fastest) with edge
/// `voxel_size` m, as quads sharing their corner points. Faces on the box boundary are not part
/// of the pore surface and are left out.
pub fn voxel_surface(title: &str, dims: [usize; 3], voxel_size: f64, pore: &[bool]) -> Vtk {
    let [nx, ny, nz] = dims;
    let at = |i: usize, j: usize, k: usize| pore[i + nx * (j + ny * k)];
    let mut corners: HashMap<[usize; 3], u64> = HashMap::new();
    let mut points: Vec<f64> = Vec::new();
    let mut connectivity = Vec::new();
    let mut corner = |c: [usize; 3], points: &mut Vec<f64>| -> u64 {
        *corners.entry(c).or_insert_with(|| {
            points.extend(c.iter().map(|&v| v as f64 * voxel_size));
            (points.len() / 3 - 1) as u64
        })
    };
    // For each axis a, the face between voxel p and p + e_a, spanned by the other two axes.
    for a in 0..3 {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = [i, j, k];
                    if p[a] + 1 >= dims[a] {
                        continue;
                    }
                    let mut q = p;
                    q[a] += 1;
                    if at(p[0], p[1], p[2]) == at(q[0], q[1], q[2]) {
                        continue;
                    }
                    let mut base = p;
                    base[a] += 1;
                    let mut quad = [base; 4];
                    quad[1][b] += 1;
                    quad[2][b] += 1;
                    quad[2][c] += 1;
                    quad[3][c] += 1;
                    for v in quad {
                        connectivity.push(corner(v, &mut points));
                    }
                }
            }
        }
    }
    let faces = connectivity.len() as u64 / 4;
    model(
        title,
        PolyDataPiece {
            points: IOBuffer::F64(points),
            verts: None,
            lines: None,
            polys: Some(VertexNumbers::XML {
                connectivity,
                offsets: (1..=faces).map(|f| 4 * f).collect(),
            }),
            strips: None,
            data: Attributes::new(),
        },
    )
}

/// Faces [`voxel_surface`] would write (to decide whether it is worth writing).
pub fn voxel_surface_faces(dims: [usize; 3], pore: &[bool]) -> usize {
    let [nx, ny, _] = dims;
    let stride = [1, nx, nx * ny];
    let mut n = 0;
    for (idx, &p) in pore.iter().enumerate() {
        let coord = [idx % nx, (idx / nx) % ny, idx / (nx * ny)];
        for a in 0..3 {
            if coord[a] + 1 < dims[a] && pore[idx + stride[a]] != p {
                n += 1;
            }
        }
    }
    n
}

/// The model as .vtp bytes.
pub fn to_vtp_bytes(vtk: Vtk) -> Result<Vec<u8>, vtkio::Error> {
    let mut bytes = Vec::new();
    vtk.write_xml(&mut bytes)?;
    Ok(bytes)
}

/// A ParaView collection: each (time s, file name relative to the .pvd) as one time step.
pub fn pvd(entries: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, file) in entries {
        s.push_str(&format!(
            "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{file}\"/>\n"
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(vtk: Vtk) -> PolyDataPiece {
        let DataSet::PolyData { pieces, .. } = vtk.data else {
            panic!("not poly data")
        };
        let Piece::Inline(p) = pieces.into_iter().next().unwrap() else {
            panic!("not inline")
        };
        *p
    }

    #[test]
    fn particles_read_back_with_vtkio() {
        let pos = [[1e-5, 2e-5, 3e-5], [4e-5, 5e-5, 6e-5]];
        let vtk = points(
            "t",
            &pos,
            vec![
                PointArray {
                    name: "diameter".into(),
                    components: 1,
                    values: vec![1e-5, 2e-5],
                },
                PointArray {
                    name: "velocity".into(),
                    components: 3,
                    values: vec![1.0, 0.0, 0.0, 0.5, 0.5, 0.0],
                },
            ],
        );
        let back = Vtk::parse_xml(std::io::Cursor::new(to_vtp_bytes(vtk).unwrap())).unwrap();
        let p = piece(back);
        assert_eq!(p.num_points(), 2);
        assert_eq!(
            p.points.into_vec::<f64>().unwrap(),
            pos.iter().flatten().copied().collect::<Vec<_>>()
        );
        let Attribute::DataArray(d) = &p.data.point[1] else {
            panic!()
        };
        assert_eq!(d.name, "velocity");
        assert_eq!(
            d.data.clone().into_vec::<f32>().unwrap(),
            vec![1.0, 0.0, 0.0, 0.5, 0.5, 0.0]
        );
    }

    #[test]
    fn a_single_solid_voxel_has_six_faces_and_eight_corners() {
        // 3³ pore with the centre voxel solid.
        let mut pore = vec![true; 27];
        pore[13] = false;
        assert_eq!(voxel_surface_faces([3, 3, 3], &pore), 6);
        let vtk = voxel_surface("s", [3, 3, 3], 1e-6, &pore);
        let back = Vtk::parse_xml(std::io::Cursor::new(to_vtp_bytes(vtk).unwrap())).unwrap();
        let p = piece(back);
        assert_eq!(p.num_points(), 8);
        let Some(VertexNumbers::XML { offsets, .. }) = p.polys else {
            panic!("no polys")
        };
        assert_eq!(offsets, vec![4, 8, 12, 16, 20, 24]);
        let coords = p.points.into_vec::<f64>().unwrap();
        assert!(coords
            .iter()
            .all(|&c| (c - 1e-6).abs() < 1e-18 || (c - 2e-6).abs() < 1e-18));
    }

    #[test]
    fn a_collection_lists_its_steps() {
        let text = pvd(&[(0.5, "p_0000.vtp".into()), (1.0, "p_0001.vtp".into())]);
        assert!(text.contains("timestep=\"5e-1\" group=\"\" part=\"0\" file=\"p_0000.vtp\""));
        assert_eq!(text.matches("<DataSet").count(), 2);
    }
}
