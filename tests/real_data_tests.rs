//! Reads the real segmented microCT images in ../shared/data (Berea, Ketton) and checks their
//! dims and porosity against the measured values in that folder's README.

use std::path::Path;
use std::time::Instant;

use poretrap::image::raw::SampleType;
use poretrap::image::read::{read_image, ReadOptions};
use poretrap::image::resample::{crop_mask, downsample_mask};
use poretrap::image::segment::{segment, Segmentation};
use poretrap::image::voxel::{PoreMask, VoxelImage};

mod common;
use common::data_file;

fn load(path: &Path, opts: &ReadOptions) -> VoxelImage {
    let t = Instant::now();
    let img = read_image(path, opts).unwrap_or_else(|e| panic!("{e}"));
    println!(
        "loaded {} ({:?} {}) in {:.3} s",
        path.display(),
        img.dims,
        img.samples.type_name(),
        t.elapsed().as_secs_f64()
    );
    img
}

fn pore_label_0(img: &VoxelImage) -> PoreMask {
    let t = Instant::now();
    let m = segment(
        img,
        &Segmentation::Label(0.0),
        img.voxel_size.unwrap_or(1.0),
    );
    println!("segmented in {:.3} s", t.elapsed().as_secs_f64());
    m
}

#[test]
fn berea_400_tiff_from_zip() {
    let Some(p) = data_file("berea/berea_400_tif.zip") else {
        return;
    };
    let img = load(&p, &ReadOptions::default());
    assert_eq!(img.dims, [400, 400, 400]);
    assert_eq!(img.samples.type_name(), "u8");
    assert_eq!(img.voxel_size, None, "the stack states no voxel size");
    let m = pore_label_0(&img);
    let phi = m.porosity();
    println!("berea 400^3 porosity {phi:.5}");
    assert!((phi - 0.1964).abs() <= 0.0005, "porosity {phi}");
    // values as stored: only 0 and 255
    let mut seen = [false; 256];
    if let poretrap::image::voxel::Samples::U8(v) = &img.samples {
        v.iter().for_each(|&x| seen[x as usize] = true);
    }
    let values: Vec<usize> = (0..256).filter(|&i| seen[i]).collect();
    assert_eq!(values, vec![0, 255]);

    // the 200^3 crop file is voxels [100, 300) of this image
    if let Some(c) = data_file("berea/berea_200_crop.raw.gz") {
        let crop = load(
            &c,
            &ReadOptions {
                dims: Some([200, 200, 200]),
                sample: Some(SampleType::U8),
                ..Default::default()
            },
        );
        let ours = crop_mask(&m, [100, 100, 100], [200, 200, 200]).unwrap();
        let theirs = segment(&crop, &Segmentation::Label(0.0), 1.0);
        assert_eq!(ours.pore, theirs.pore);
    }

    let t = Instant::now();
    let coarse = downsample_mask(&m, 2);
    println!(
        "downsampled x2 in {:.3} s: porosity {:.5}",
        t.elapsed().as_secs_f64(),
        coarse.porosity()
    );
    assert_eq!(coarse.dims, [200, 200, 200]);
    assert!((coarse.porosity() - phi).abs() < 0.03);
}

#[test]
fn berea_200_crop_raw_gz() {
    let Some(p) = data_file("berea/berea_200_crop.raw.gz") else {
        return;
    };
    let opts = ReadOptions {
        dims: Some([200, 200, 200]),
        sample: Some(SampleType::U8),
        voxel_size: Some(5.345e-6),
        ..Default::default()
    };
    let img = load(&p, &opts);
    assert_eq!(img.dims, [200, 200, 200]);
    assert_eq!(img.voxel_size, Some(5.345e-6));
    let m = pore_label_0(&img);
    let phi = m.porosity();
    println!("berea 200^3 crop porosity {phi:.5}");
    assert!((phi - 0.1987).abs() <= 0.0005, "porosity {phi}");
    // 0 pore / 1 solid: Otsu on a two-valued image splits the two labels
    let otsu = segment(&img, &Segmentation::Otsu { pore_below: true }, 5.345e-6);
    assert_eq!(otsu.pore, m.pore);

    // wrong dims: inflating stops one byte past what the dims need (a gzip bomb cannot
    // allocate more than the header says), so the message says "more than"
    let bad = ReadOptions {
        dims: Some([200, 200, 199]),
        ..opts.clone()
    };
    let e = read_image(&p, &bad).unwrap_err().to_string();
    assert!(
        e.ends_with(
            "the gzip stream holds more than the 7960000 bytes that dims [200, 200, 199] of u8 need \
             (the dims, sample type or header size do not match the file)"
        ),
        "{e}"
    );
}

#[test]
fn ketton_256_tiff_from_zip() {
    let Some(p) = data_file("ketton/ketton_256_tif.zip") else {
        return;
    };
    let img = load(&p, &ReadOptions::default());
    assert_eq!(img.dims, [256, 256, 256]);
    let m = pore_label_0(&img);
    let phi = m.porosity();
    println!("ketton 256^3 porosity {phi:.5}");
    assert!((phi - 0.12686).abs() <= 0.0005, "porosity {phi}");
}
