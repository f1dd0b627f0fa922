"""File formats: H5Part particle frames, PLY meshes."""
