"""Reads a map image's georeferencing back with GDAL (through rasterio), as QGIS would, and
prints what the Rust test checks as JSON: the CRS's projection and centre, the bounds, the
pixel size, and each landmark of a GeoJSON transformed from WGS84 into the image's CRS."""
import json
import sys

import rasterio
from rasterio.warp import transform

png, geojson = sys.argv[1], sys.argv[2]
with rasterio.open(png) as d:
    crs = d.crs.to_dict() if d.crs else {}
    landmarks = []
    for f in json.load(open(geojson))["features"]:
        lon, lat = f["geometry"]["coordinates"]
        x, y = transform("EPSG:4326", d.crs, [lon], [lat])
        row, col = d.index(x[0], y[0])
        p = f["properties"]
        landmarks.append({"x": x[0], "y": y[0], "north_m": p["north_m"], "east_m": p["east_m"],
                          "row": row, "col": col})
    print(json.dumps({
        "proj": crs.get("proj"), "lat_0": crs.get("lat_0"), "lon_0": crs.get("lon_0"),
        "bounds": [d.bounds.left, d.bounds.bottom, d.bounds.right, d.bounds.top],
        "res": list(d.res), "width": d.width, "height": d.height, "landmarks": landmarks,
    }))
