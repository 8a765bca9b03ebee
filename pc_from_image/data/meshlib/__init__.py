"""Mesh library of artist-made models from Debian packages (`pcfi meshes import`, docs/data.md).

    packages.py    fetch (apt-get download) / unpack (dpkg -x) the .deb files, or take them from --from
    properties.py  Java .properties files (Sweet Home 3D catalogs)
    licences.py    licence of a file from a Debian machine-readable copyright file
    categories.py  catalog names -> the 13 ShapeNet categories or other:<name>
    sources.py     the model candidates of each source package (sweethome3d, torcs, flightgear)
    assimp.py      AC3D -> OBJ with Debian's assimp command
    textured.py    TexturedMesh: one mesh + per-face materials + UVs, normalised, GLB in and out
    library.py     import_library: the resumable, de-duplicating import and manifest.json
    render_library.py  the library rendered into the `pcfi synth` format (`pcfi render --meshes`)
    mix.py         a data set mixing two rendered sets in a stated ratio per category
"""
