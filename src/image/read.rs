//! (interim)
use super::raw::{ByteOrder, SampleType};
use crate::geom::Dims;
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    pub dims: Option<Dims>,
    pub sample: Option<SampleType>,
    pub byte_order: ByteOrder,
    pub header_bytes: usize,
    pub voxel_size: Option<f64>,
}
