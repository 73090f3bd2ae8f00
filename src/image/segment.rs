//! (interim)
#[derive(Clone, Debug, PartialEq)]
pub enum Segmentation {
    Label(f64),
    Threshold { value: f64, pore_below: bool },
    Otsu { pore_below: bool },
}
