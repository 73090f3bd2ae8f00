//! Voxel fields for ParaView: XML ImageData (.vti) with one value per voxel as cell data
//! (spacing in m, origin at the image corner), written with vtkio.

use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataSet, ElementType, Extent, IOBuffer, ImageDataPiece,
    Piece, Version, Vtk,
};

/// One named cell array: `components` values per voxel, voxel-major, x fastest.
pub struct CellArray {
    pub name: String,
    pub components: u32,
    pub values: Vec<f32>,
}

/// An ImageData model of `dims` voxels of edge `voxel_size` m with the given cell arrays.
pub fn voxel_field(dims: [usize; 3], voxel_size: f64, title: &str, arrays: Vec<CellArray>) -> Vtk {
    let extent = Extent::Ranges([
        0..=(dims[0] as i32),
        0..=(dims[1] as i32),
        0..=(dims[2] as i32),
    ]);
    let cell = arrays
        .into_iter()
        .map(|a| {
            let element = if a.components == 3 {
                ElementType::Vectors
            } else {
                ElementType::Scalars {
                    num_comp: a.components,
                    lookup_table: None,
                }
            };
            Attribute::DataArray(vtkio::model::DataArray {
                name: a.name,
                elem: element,
                data: IOBuffer::F32(a.values),
            })
        })
        .collect();
    Vtk {
        version: Version::new((1, 0)),
        title: title.to_string(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::ImageData {
            extent: extent.clone(),
            origin: [0.0; 3],
            spacing: [voxel_size as f32; 3],
            meta: None,
            pieces: vec![Piece::Inline(Box::new(ImageDataPiece {
                extent,
                data: Attributes {
                    point: Vec::new(),
                    cell,
                },
            }))],
        },
    }
}

/// The model as .vti bytes (inline base64 binary, uncompressed: vtkio 0.6 writes a zlib block
/// header that neither it nor VTK reads back, so compression stays off).
pub fn to_vti_bytes(vtk: Vtk) -> Result<Vec<u8>, vtkio::Error> {
    let mut bytes = Vec::new();
    vtk.write_xml(&mut bytes)?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_field_reads_back_with_vtkio() {
        let dims = [3, 2, 2];
        let n = 12;
        let velocity: Vec<f32> = (0..3 * n).map(|i| i as f32 * 0.5).collect();
        let pressure: Vec<f32> = (0..n).map(|i| i as f32).collect();
        let vtk = voxel_field(
            dims,
            2e-6,
            "test",
            vec![
                CellArray {
                    name: "U".into(),
                    components: 3,
                    values: velocity.clone(),
                },
                CellArray {
                    name: "p".into(),
                    components: 1,
                    values: pressure.clone(),
                },
            ],
        );
        let bytes = to_vti_bytes(vtk).unwrap();
        let back = Vtk::parse_xml(std::io::Cursor::new(bytes)).unwrap();
        let DataSet::ImageData {
            pieces, spacing, ..
        } = back.data
        else {
            panic!("not image data")
        };
        assert!((spacing[0] - 2e-6).abs() < 1e-12);
        let Piece::Inline(piece) = &pieces[0] else {
            panic!("not inline")
        };
        let names: Vec<String> = piece
            .data
            .cell
            .iter()
            .map(|a| match a {
                Attribute::DataArray(d) => d.name.clone(),
                Attribute::Field { name, .. } => name.clone(),
            })
            .collect();
        assert_eq!(names, vec!["U", "p"]);
        match &piece.data.cell[0] {
            Attribute::DataArray(d) => {
                assert_eq!(d.data.clone().into_vec::<f32>().unwrap(), velocity)
            }
            _ => panic!(),
        }
    }
}
