//! Pore-space analysis of the real Berea images (../shared/data/berea) against the facts in
//! that folder's README: porosity, the connected cluster, percolation diameters.

mod common;

use poretrap::geom::Axis;
use poretrap::image::pore_space::PoreSpace;
use poretrap::image::read::ReadOptions;
use poretrap::image::segment::Segmentation;
use poretrap::pipeline::load::load_pore_mask;
use poretrap::pipeline::plan::ImagePlan;

fn plan(path: std::path::PathBuf, dims: Option<[usize; 3]>) -> ImagePlan {
    ImagePlan {
        path,
        read: ReadOptions {
            dims,
            voxel_size: Some(5.345e-6),
            ..Default::default()
        },
        segmentation: Segmentation::Label(0.0),
        crop: None,
        downsample: 1,
    }
}

fn report(name: &str, ps: &PoreSpace) {
    for a in Axis::ALL {
        let s = ps.stats.get(a);
        let p = ps.percolation.get(a).expect("percolates");
        println!(
            "{name} {a}: porosity {:.5} connected {:.5} isolated {:.5} dead-end {:.5}; percolation diameter {:.2} um ({:.2} voxels)",
            s.porosity, s.connected_porosity, s.isolated_porosity, s.dead_end_porosity,
            p.diameter_m * 1e6, p.diameter_voxels
        );
    }
}

#[test]
fn berea_crop_pore_space() {
    let Some(path) = common::data_file("berea/berea_200_crop.raw.gz") else {
        return;
    };
    let mask = load_pore_mask(&plan(path, Some([200, 200, 200])))
        .unwrap()
        .mask;
    assert!((mask.porosity() - 0.1987).abs() < 0.0005);
    let ps = PoreSpace::analyse(&mask, Axis::X).unwrap();
    report("berea 200^3", &ps);
    for a in Axis::ALL {
        let s = ps.stats.get(a);
        // Porosity splits exactly into connected + dead-end + isolated.
        let sum = s.connected_porosity + s.dead_end_porosity + s.isolated_porosity;
        assert!((sum - s.porosity).abs() < 1e-12);
        assert!(s.connected_porosity > 0.19 && s.connected_porosity < s.porosity);
        let p = ps.percolation.get(a).unwrap();
        // Throats of Berea: a few voxels (tens of µm); well below the mean pore size.
        assert!(p.diameter_voxels > 2.0 && p.diameter_voxels < 10.0, "{p:?}");
    }
    // The fluid domain is the cluster percolating along x.
    let fluid = ps.fluid.pore.iter().filter(|&&p| p).count() as f64 / 8e6;
    assert!((fluid - ps.stats.x.connected_porosity).abs() < 1e-12);
}

#[test]
fn berea_400_pore_space() {
    let Some(path) = common::data_file("berea/berea_400_tif.zip") else {
        return;
    };
    let mask = load_pore_mask(&plan(path, None)).unwrap().mask;
    assert_eq!(mask.dims, [400, 400, 400]);
    assert!(
        (mask.porosity() - 0.1964).abs() < 0.0005,
        "{}",
        mask.porosity()
    );
    let ps = PoreSpace::analyse(&mask, Axis::X).unwrap();
    report("berea 400^3", &ps);
    // README: the largest face-connected cluster holds 0.1952 and spans all three axes.
    for a in Axis::ALL {
        let s = ps.stats.get(a);
        assert!((s.connected_porosity - 0.1952).abs() < 0.0005, "{a}: {s:?}");
    }
}
