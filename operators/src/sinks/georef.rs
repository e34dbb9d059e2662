//! Where a map image lies on the Earth, for GIS: beside `NAME.png`, a world file (`NAME.pgw`),
//! an ESRI projection file (`NAME.prj`) and GDAL's own sidecar (`NAME.png.aux.xml`, which QGIS
//! and anything else built on GDAL read first).
//!
//! The maps are drawn on sonarflow's local tangent plane: north and east metres from the
//! local frame's origin, exact on the WGS84 ellipsoid (`crate::geo`). The projection that is
//! that plane is the ellipsoidal orthographic projection centred on the origin (PROJ's
//! `+proj=ortho` on an ellipsoid is the local east-north tangent plane), so the files declare
//! it with the origin as its centre, and the image's own pixels need no resampling.

use crate::geo::LocalFrame;
use crate::msg::SwathPose;
use std::path::{Path, PathBuf};

/// The local frame's origin, recovered from one swath that carries both its local and its
/// geographic position (maps do not carry the origin itself). Newton steps on the frame's
/// exact conversion: three reach well below a millimetre within tens of kilometres.
pub fn frame_origin(s: &SwathPose) -> Option<(f64, f64)> {
    if !(s.lat_deg.is_finite() && s.lon_deg.is_finite()) {
        return None;
    }
    let at_swath = LocalFrame::new(s.lat_deg, s.lon_deg);
    let (mut lat, mut lon, _) = at_swath.to_geodetic([-s.north_m, -s.east_m, 0.0]);
    for _ in 0..3 {
        let f = LocalFrame::new(lat, lon);
        let p = f.to_local(s.lat_deg, s.lon_deg, 0.0);
        // The origin moves by the residual (the swath appears too far north: move north).
        let (dn, de) = (p[0] - s.north_m, p[1] - s.east_m);
        (lat, lon, _) = f.to_geodetic([dn, de, 0.0]);
    }
    Some((lat, lon))
}

/// The projection of the local tangent plane centred on `(lat, lon)`, as ESRI WKT (`.prj`).
pub fn wkt(lat: f64, lon: f64) -> String {
    format!(
        "PROJCS[\"sonarflow local tangent plane\",GEOGCS[\"GCS_WGS_1984\",\
         DATUM[\"D_WGS_1984\",SPHEROID[\"WGS_1984\",6378137.0,298.257223563]],\
         PRIMEM[\"Greenwich\",0.0],UNIT[\"Degree\",0.0174532925199433]],\
         PROJECTION[\"Orthographic\"],PARAMETER[\"False_Easting\",0.0],\
         PARAMETER[\"False_Northing\",0.0],PARAMETER[\"Longitude_Of_Center\",{lon:.10}],\
         PARAMETER[\"Latitude_Of_Center\",{lat:.10}],UNIT[\"Meter\",1.0]]"
    )
}

fn sidecar(png: &Path, ext: &str) -> PathBuf {
    png.with_extension(ext)
}

/// Writes the three sidecars of an image whose pixel (0, 0) is the cell with its north-west
/// corner at (`north_m`, `east_m`), `res` metres a pixel, on the frame centred at `origin`.
pub fn write(
    png: &Path,
    north_m: f64,
    east_m: f64,
    res: f64,
    origin: (f64, f64),
) -> Result<(), sonarflow_runtime::OpError> {
    // World file: pixel size in x, two rotations, pixel size in y (negative: rows go south),
    // then the centre of the upper-left pixel.
    let world = format!(
        "{res:.6}\n0.0\n0.0\n{:.6}\n{:.6}\n{:.6}\n",
        -res,
        east_m + res / 2.0,
        north_m - res / 2.0
    );
    super::write_file(&sidecar(png, "pgw"), world)?;
    let wkt = wkt(origin.0, origin.1);
    super::write_file(&sidecar(png, "prj"), &wkt)?;
    // GDAL's sidecar: the same placement as its geotransform (the upper-left corner, not
    // the pixel's centre) and the projection.
    let mut aux = png.as_os_str().to_owned();
    aux.push(".aux.xml");
    let xml = format!(
        "<PAMDataset>\n  <SRS>{}</SRS>\n  <GeoTransform>{east_m:.6}, {res:.6}, 0.0, {north_m:.6}, 0.0, {:.6}</GeoTransform>\n</PAMDataset>\n",
        wkt.replace('"', "&quot;"),
        -res
    );
    super::write_file(Path::new(&aux), xml)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sonarflow_runtime::Timestamp;

    #[test]
    fn the_origin_is_recovered_from_a_swath_to_below_a_millimetre() {
        let (lat0, lon0) = (48.4454, -68.8279);
        let f = LocalFrame::new(lat0, lon0);
        for (n, e) in [(0.0, 0.0), (350.0, -1200.0), (-8000.0, 6000.0)] {
            // A swath at sea level, placed as the sources place it (`to_local` at height 0).
            let (lat, lon, _) = f.to_geodetic([n, e, 0.0]);
            let [n, e, _] = f.to_local(lat, lon, 0.0);
            let s = SwathPose {
                time: Timestamp(0),
                ping_number: 0,
                north_m: n,
                east_m: e,
                heading_deg: 0.0,
                altitude_m: 10.0,
                lat_deg: lat,
                lon_deg: lon,
            };
            let (la, lo) = frame_origin(&s).unwrap();
            let back = LocalFrame::new(la, lo).to_local(lat0, lon0, 0.0);
            assert!(back[0].hypot(back[1]) < 1e-3, "{n} {e}: {back:?}");
        }
    }
}
