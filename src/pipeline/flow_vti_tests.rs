use super::*;
use crate::geom::Axis;
use crate::native::stokes::{self, StokesParams};
use crate::pipeline::flow_stage::outcome_of_native;
use crate::post::vtk_field_check::read_back;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataArray, DataSet, ElementType, Extent, IOBuffer,
    ImageDataPiece, Piece, Version, Vtk,
};

/// 9 x 6 x 5 voxels of 2 µm: a 3 x 3 duct along x, a side pocket, a shaft up to the top
/// face, and an isolated pore (the solver drops it; the mask keeps it).
fn mask() -> PoreMask {
    let dims = [9usize, 6, 5];
    let mut pore = vec![false; dims.iter().product()];
    let mut set = |i: usize, j: usize, k: usize| pore[i + dims[0] * (j + dims[1] * k)] = true;
    for i in 0..9 {
        for j in 1..4 {
            for k in 1..4 {
                set(i, j, k);
            }
        }
    }
    set(4, 4, 2);
    set(4, 5, 2);
    for k in 0..5 {
        set(6, 2, k);
    }
    set(1, 5, 0);
    PoreMask::new(dims, 2e-6, pore)
}

fn solve(axis: Axis) -> FluidField {
    let params = StokesParams {
        axis,
        tolerance: 1e-10,
        ..StokesParams::default()
    };
    stokes::solve(&mask(), &params, None, &mut |_| {}).unwrap()
}

fn all_fields(compression: VtkCompression) -> OutputPlan {
    OutputPlan {
        flow_fields: vec![
            FlowFieldKind::Velocity,
            FlowFieldKind::Pressure,
            FlowFieldKind::Fluid,
        ],
        vtk_compression: compression,
    }
}

/// The file as the run wrote it before it streamed (vtkio, inline base64, dense copies of
/// every array): cell_velocity() and pressure_dense() of the field and the fluid mask.
fn old_vti(field: &FluidField, fluid: &PoreMask) -> Vec<u8> {
    let arrays = [
        (
            "U",
            ElementType::Vectors,
            field.cell_velocity().iter().flatten().copied().collect(),
        ),
        (
            "p",
            ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            },
            field.pressure_dense(),
        ),
        (
            "fluid",
            ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            },
            fluid.pore.iter().map(|&p| f32::from(u8::from(p))).collect(),
        ),
    ];
    let d = field.dims.map(|n| n as i32);
    let extent = Extent::Ranges([0..=d[0], 0..=d[1], 0..=d[2]]);
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: "old".into(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::ImageData {
            extent: extent.clone(),
            origin: [0.0; 3],
            spacing: [field.voxel_size as f32; 3],
            meta: None,
            pieces: vec![Piece::Inline(Box::new(ImageDataPiece {
                extent,
                data: Attributes {
                    point: Vec::new(),
                    cell: arrays
                        .into_iter()
                        .map(|(name, elem, values)| {
                            Attribute::DataArray(DataArray {
                                name: name.into(),
                                elem,
                                data: IOBuffer::F32(values),
                            })
                        })
                        .collect(),
                },
            }))],
        },
    };
    let mut bytes = Vec::new();
    vtk.write_xml(&mut bytes).unwrap();
    bytes
}

/// Name and values of every cell array vtkio reads from `bytes` (inline base64 files only: it
/// cannot parse raw appended bytes, see `post::vtk_field_tests`).
fn vtkio_arrays(bytes: &[u8]) -> Vec<(String, Vec<f32>)> {
    let vtk = Vtk::parse_xml(std::io::Cursor::new(bytes)).unwrap();
    let DataSet::ImageData { pieces, .. } = vtk.data else {
        panic!("not image data")
    };
    let Piece::Inline(piece) = &pieces[0] else {
        panic!("not inline")
    };
    piece
        .data
        .cell
        .iter()
        .map(|a| match a {
            Attribute::DataArray(d) => (d.name.clone(), d.data.clone().into_vec().unwrap()),
            Attribute::Field { name, .. } => panic!("field {name}"),
        })
        .collect()
}

#[test]
fn the_streamed_native_field_holds_the_old_files_values() {
    let dir = tempfile::tempdir().unwrap();
    let fluid = mask();
    for axis in [Axis::X, Axis::Z] {
        let field = solve(axis);
        assert!(field.converged && field.dropped_voxels > 0);
        let old = vtkio_arrays(&old_vti(&field, &fluid));
        let flow = outcome_of_native(field.clone(), 1);
        for compression in [VtkCompression::Zlib, VtkCompression::None] {
            let path = dir.path().join(format!("flow_{axis}.vti"));
            let written = write_flow_vti(&path, &flow, &fluid, &all_fields(compression))
                .unwrap()
                .unwrap();
            let bytes = std::fs::read(&path).unwrap();
            assert_eq!(written.file_bytes, bytes.len() as u64);
            let back = read_back(&bytes);
            assert_eq!(back.dims, [9, 6, 5]);
            assert_eq!(back.spacing, [2e-6; 3]);
            assert_eq!(back.compressed, compression == VtkCompression::Zlib);
            assert_eq!(back.active, (Some("p".into()), Some("U".into())));
            assert_eq!(back.blocks, written.arrays);
            let new: Vec<(String, Vec<f32>)> = back
                .arrays
                .iter()
                .map(|(name, _, v)| (name.clone(), v.clone()))
                .collect();
            // bit for bit what the dense copies held
            assert_eq!(new, old, "{axis} {compression:?}");
            assert!(new[0].1.iter().any(|&u| u != 0.0) && new[1].1.iter().any(|&p| p != 0.0));
            let text = String::from_utf8_lossy(&bytes[..300]);
            assert!(
                text.contains(&format!(
                    "poretrap native flow along {axis}: cell arrays U, p, fluid (U in m/s"
                )),
                "{text}"
            );
        }
    }
}

#[test]
fn only_the_asked_arrays_are_written_and_none_writes_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let fluid = mask();
    let field = solve(Axis::X);
    let pressure = field.pressure_dense();
    let flow = outcome_of_native(field, 1);
    let path = dir.path().join("flow_x.vti");
    let plan = OutputPlan {
        flow_fields: vec![FlowFieldKind::Pressure],
        vtk_compression: VtkCompression::Zlib,
    };
    write_flow_vti(&path, &flow, &fluid, &plan)
        .unwrap()
        .unwrap();
    let back = read_back(&std::fs::read(&path).unwrap());
    assert_eq!(back.arrays, vec![("p".into(), 1, pressure)]);
    assert_eq!(back.active, (Some("p".into()), None));
    let none = OutputPlan {
        flow_fields: Vec::new(),
        vtk_compression: VtkCompression::Zlib,
    };
    let other = dir.path().join("flow_y.vti");
    assert!(write_flow_vti(&other, &flow, &fluid, &none)
        .unwrap()
        .is_none());
    assert!(!other.exists());
    // no temp or scratch file is left beside the result
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, vec!["flow_x.vti"]);
}

#[test]
fn openfoam_velocities_are_written_as_given_without_pressure() {
    let dir = tempfile::tempdir().unwrap();
    let fluid = mask();
    let mut flow = outcome_of_native(solve(Axis::X), 1);
    flow.summary.solver = "openfoam";
    let n = fluid.pore.len();
    let u: Vec<[f32; 3]> = (0..n).map(|i| [i as f32, -(i as f32), 0.5]).collect();
    flow.field = SolvedField::Centres(u.clone());
    let path = dir.path().join("flow_x.vti");
    write_flow_vti(&path, &flow, &fluid, &all_fields(VtkCompression::None))
        .unwrap()
        .unwrap();
    let back = read_back(&std::fs::read(&path).unwrap());
    let names: Vec<&str> = back.arrays.iter().map(|a| a.0.as_str()).collect();
    assert_eq!(names, vec!["U", "fluid"]);
    assert_eq!(
        back.arrays[0].2,
        u.iter().flatten().copied().collect::<Vec<_>>()
    );
    // a velocity array of the wrong grid is refused, and nothing is written
    flow.field = SolvedField::Centres(u[1..].to_vec());
    let bad = dir.path().join("bad.vti");
    let e = write_flow_vti(&bad, &flow, &fluid, &all_fields(VtkCompression::None)).unwrap_err();
    assert!(
        e.to_string().contains("269 velocities for 270 voxels"),
        "{e}"
    );
    assert!(!bad.exists());
}
