//! Input and output at the edges: codecs (bytes in, bytes out) and thin file helpers.

pub mod face_space;
pub mod frames;
pub mod fs;
pub mod gif;
pub mod gltf;
pub mod image;
pub mod inputs;
pub mod landmarks;
pub mod memory;
pub mod net_dxf;
pub mod net_page;
pub mod net_pdf;
pub mod net_svg;
pub mod obj;
pub mod output;
pub mod poster_svg;
pub mod profile;
pub mod relief_dir;
pub mod stl;
pub mod threemf;
pub mod viewer_html;
pub mod weights;
