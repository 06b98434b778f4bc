#!/usr/bin/env python3
"""Writes the pbrt-v3 feature scenes (scenes/NAME.pbrt) and their manifest (features.json);
with --pbrt PATH, also renders each scene that should render with pbrt-v3 into
pbrt-v3/NAME.exr. The references have the scenes' own sample counts: pbrt-v3 scales its ray
differentials by 1/sqrt(spp), so a texture's filtering depends on the count.

Each scene is one small room (a floor, a back wall, a subject, two lights) with one feature
of pbrt-v3's format changed, one scene per feature, in the categories real scenes use:
cameras, samplers, lights, materials, shapes, textures, instancing and integrators. A scene
that parallax refuses says so in the manifest, with the words its error must contain.

    python3 make.py                      # scenes and manifest
    python3 make.py --pbrt /path/to/pbrt # and the references (pbrt-v3, upstream 13d871f)
"""
import argparse
import json
import os
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
RES = 64
SPP = 16

CAMERA = 'LookAt 0 1.6 -5  0 0.7 0  0 1 0\nCamera "perspective" "float fov" [38]\n'
SAMPLER = f'Sampler "halton" "integer pixelsamples" [{SPP}]\n'
INTEGRATOR = 'Integrator "whitted" "integer maxdepth" [5]\n'
LIGHTS = (
    'LightSource "distant" "point from" [2 4 -3] "point to" [0 0 0] "rgb L" [2 2 2]\n'
    'LightSource "point" "point from" [-2 3 -2] "rgb I" [4 4 4]\n'
)
ROOM = (
    'AttributeBegin\nMaterial "matte" "rgb Kd" [0.5 0.5 0.5]\n'
    'Shape "trianglemesh" "point P" [-4 0 -6 4 0 -6 4 0 3 -4 0 3] "integer indices" [0 1 2 0 2 3]\n'
    'Shape "trianglemesh" "point P" [-4 0 2 4 0 2 4 4 2 -4 4 2] "integer indices" [0 2 1 0 3 2]\n'
    'AttributeEnd\n'
)
SUBJECT = (
    'AttributeBegin\nTranslate 0 0.8 0\nMaterial "plastic" "rgb Kd" [0.6 0.3 0.2] '
    '"rgb Ks" [0.3 0.3 0.3] "float roughness" [0.05]\nShape "sphere" "float radius" [0.8]\n'
    'AttributeEnd\n'
)
# A textured floor quad with (u, v) over [0, 1]², for the texture scenes.
UV_FLOOR = (
    'Shape "trianglemesh" "point P" [-4 0 -6 4 0 -6 4 0 3 -4 0 3] "integer indices" [0 1 2 0 2 3] '
    '"float uv" [0 0 1 0 1 1 0 1]\n'
)
IMAGES = "../../pbrt-textures/grad.png"
SKY = "../../pbrt-envmap/sky.exr"


def scene(camera=CAMERA, sampler=SAMPLER, integrator=INTEGRATOR, lights=LIGHTS, room=ROOM,
          subject=SUBJECT, before=""):
    film = (f'Film "image" "integer xresolution" [{RES}] "integer yresolution" [{RES}] '
            '"string filename" "pbrt-v3.exr"\n')
    return (camera + film + sampler + integrator + "WorldBegin\n" + before + lights + room
            + subject + "WorldEnd\n")


def on_sphere(material, shape='Shape "sphere" "float radius" [0.8]'):
    return f'AttributeBegin\nTranslate 0 0.8 0\n{material}\n{shape}\nAttributeEnd\n'


def textured_floor(textures, kd='"texture Kd" "t"', extra=""):
    return (textures + 'AttributeBegin\nMaterial "matte" ' + kd + "\n" + extra + UV_FLOOR
            + 'Shape "trianglemesh" "point P" [-4 0 2 4 0 2 4 4 2 -4 4 2] '
            '"integer indices" [0 2 1 0 3 2]\nAttributeEnd\n')


def textured_sphere(textures, material='Material "matte" "texture Kd" "t"', scale=None):
    """The subject sphere with `textures` declared in its attribute block (pbrt-v3 scopes
    textures by attributes), under `Scale scale` where given: 3D textures take the transform
    current where they are declared."""
    if scale is None:
        return (f'AttributeBegin\n{textures}Translate 0 0.8 0\n{material}\n'
                'Shape "sphere" "float radius" [0.8]\nAttributeEnd\n')
    return (f'AttributeBegin\nTranslate 0 0.8 0\nScale {scale} {scale} {scale}\n{textures}'
            f'Scale {1 / scale} {1 / scale} {1 / scale}\n{material}\n'
            'Shape "sphere" "float radius" [0.8]\nAttributeEnd\n')


def shape(line, transform='Translate 0 0.8 0\nRotate -90 1 0 0'):
    return on_sphere(f'{transform}\nMaterial "matte" "rgb Kd" [0.7 0.5 0.3]', line)


def area(shape_line, transform="Translate 0 2.2 -0.5", l="[3 3 3]"):
    return (f'AttributeBegin\n{transform}\nAreaLightSource "diffuse" "rgb L" {l}\n'
            f'Material "matte" "rgb Kd" [0 0 0]\n{shape_line}\nAttributeEnd\n')


DIM = 'LightSource "point" "point from" [-2 3 -2] "rgb I" [1 1 1]\n'

FEATURES = {
    # Cameras.
    "camera-perspective": scene(),
    "camera-thin-lens": scene(camera=CAMERA.replace(
        "[38]", '[38] "float lensradius" [0.15] "float focaldistance" [3]')),
    "camera-orthographic": scene(camera='LookAt 0 1.6 -5  0 0.7 0  0 1 0\n'
                                 'Camera "orthographic" "float screenwindow" [-2 2 -2 2]\n'),
    "camera-orthographic-scaled": scene(camera='Scale 0.5 0.5 1\nLookAt 0 1.6 -5  0 0.7 0  0 1 0\n'
                                        'Camera "orthographic"\n'),
    "camera-frameaspectratio": scene(camera=CAMERA.replace(
        "[38]", '[38] "float frameaspectratio" [1.5]')),
    "camera-halffov": scene(camera=CAMERA.replace('"float fov" [38]', '"float halffov" [15]')),
    "camera-flipped": scene(camera='Scale -1 1 1\n' + CAMERA),
    "camera-environment": scene(camera='LookAt 0 1.6 -2  0 0.7 0  0 1 0\n'
                                'Camera "environment"\n'),
    "camera-screenwindow": scene(camera=CAMERA.replace(
        "[38]", '[38] "float screenwindow" [-0.5 1 -0.75 0.75]')),
    "camera-realistic": scene(camera=CAMERA.replace('"perspective" "float fov" [38]',
                                                    '"realistic"')),
    # Samplers.
    "sampler-random": scene(sampler=f'Sampler "random" "integer pixelsamples" [{SPP}]\n'),
    "sampler-stratified": scene(sampler='Sampler "stratified" "integer xsamples" [4] '
                                '"integer ysamples" [4]\n'),
    "sampler-stratified-unjittered": scene(sampler='Sampler "stratified" "integer xsamples" [4]'
                                           ' "integer ysamples" [4] "bool jitter" "false"\n'),
    "sampler-02sequence": scene(sampler=f'Sampler "02sequence" "integer pixelsamples" [{SPP}]\n'),
    "sampler-lowdiscrepancy": scene(
        sampler=f'Sampler "lowdiscrepancy" "integer pixelsamples" [{SPP}]\n'),
    "sampler-sobol": scene(sampler=f'Sampler "sobol" "integer pixelsamples" [{SPP}]\n'),
    "sampler-maxmindist": scene(sampler=f'Sampler "maxmindist" "integer pixelsamples" [{SPP}]\n'),
    # Lights.
    "light-point-rgb-scale": scene(lights='LightSource "point" "point from" [-2 3 -2] '
                                   '"rgb I" [4 3 2] "rgb scale" [1.5 1 0.5]\n'),
    "light-point-color-scale": scene(lights='LightSource "point" "point from" [-2 3 -2] '
                                     '"color I" [4 4 4] "color scale" [0.5 1 1.5]\n'),
    "light-point-blackbody": scene(lights='LightSource "point" "point from" [-2 3 -2] '
                                   '"blackbody I" [3000 6]\n'),
    "light-point-float-scale": scene(lights='LightSource "point" "point from" [-2 3 -2] '
                                     '"rgb I" [4 4 4] "float scale" [3]\n'),
    "light-spot": scene(lights=DIM + 'LightSource "spot" "point from" [1 3 -2] "point to" '
                        '[0 0.5 0] "float coneangle" [20] "float conedelta" [8] "rgb I" [12 12 12]\n'),
    "light-spot-transformed": scene(lights=DIM + 'AttributeBegin\nTranslate 1 3 -2\n'
                                    'Rotate 60 1 0 0\nLightSource "spot" "float coneangle" [25] '
                                    '"rgb I" [12 12 12]\nAttributeEnd\n'),
    "light-distant-scale": scene(lights='LightSource "distant" "point from" [2 4 -3] '
                                 '"point to" [0 0 0] "rgb L" [2 2 2] "rgb scale" [1 0.8 0.6]\n'),
    "light-area-quad": scene(lights=DIM, subject=SUBJECT + area(
        'Shape "trianglemesh" "point P" [-0.8 0 -0.8 0.8 0 -0.8 0.8 0 0.8 -0.8 0 0.8] '
        '"integer indices" [0 2 1 0 3 2]')),
    "light-area-sphere": scene(lights=DIM, subject=SUBJECT + area(
        'Shape "sphere" "float radius" [0.3]', transform="Translate 1.2 2 -1")),
    "light-area-disk": scene(lights=DIM, subject=SUBJECT + area(
        'Shape "disk" "float radius" [0.7]', transform="Translate 0 2.4 -0.5\nRotate 90 1 0 0")),
    "light-area-cylinder": scene(lights=DIM, subject=SUBJECT + area(
        'Shape "cylinder" "float radius" [0.15] "float zmin" [-0.6] "float zmax" [0.6]',
        transform="Translate 0 2.2 -1\nRotate 90 0 1 0")),
    "light-area-twosided": scene(lights=DIM, subject=SUBJECT + area(
        'Shape "trianglemesh" "point P" [-0.8 0 -0.8 0.8 0 -0.8 0.8 0 0.8 -0.8 0 0.8] '
        '"integer indices" [0 1 2 0 2 3]', l='[3 3 3] "bool twosided" "true"')),
    "light-area-scale": scene(lights=DIM, subject=SUBJECT + area(
        'Shape "sphere" "float radius" [0.3]', transform="Translate 1.2 2 -1",
        l='[3 3 3] "rgb scale" [2 1 0.5]')),
    "light-infinite-constant": scene(lights='LightSource "infinite" "rgb L" [0.8 0.9 1]\n'),
    "light-infinite-map": scene(lights=f'AttributeBegin\nRotate -90 1 0 0\nLightSource '
                                f'"infinite" "string mapname" "{SKY}" "integer samples" [4]\n'
                                'AttributeEnd\n'),
    "light-goniometric": scene(lights=DIM + 'AttributeBegin\nTranslate 0 3 -1\nRotate 20 1 0 0\n'
                               f'LightSource "goniometric" "string mapname" "{IMAGES}" '
                               '"rgb I" [8 8 8]\nAttributeEnd\n'),
    "light-projection": scene(lights=DIM + 'AttributeBegin\nLookAt 0 3 -3  0 0.5 0  0 1 0\n'
                              f'LightSource "projection" "string mapname" "{IMAGES}" '
                              '"float fov" [40] "rgb I" [10 10 10]\nAttributeEnd\n'),
    # Materials.
    "material-matte": scene(subject=on_sphere('Material "matte" "rgb Kd" [0.2 0.5 0.7]')),
    "material-matte-oren-nayar": scene(subject=on_sphere(
        'Material "matte" "rgb Kd" [0.7 0.7 0.7] "float sigma" [30]')),
    "material-plastic-rough": scene(subject=on_sphere(
        'Material "plastic" "rgb Kd" [0.2 0.2 0.6] "rgb Ks" [0.5 0.5 0.5] '
        '"float roughness" [0.3] "bool remaproughness" "false"')),
    "material-metal-spectra": scene(subject=on_sphere(
        'Material "metal" "spectrum eta" [400 0.3 500 0.9 600 0.2 700 0.15] '
        '"spectrum k" [400 1.9 500 1.8 600 3.0 700 4.0] '
        '"float roughness" [0.1]')),
    "material-metal-anisotropic": scene(subject=on_sphere(
        'Material "metal" "float uroughness" [0.02] "float vroughness" [0.3]')),
    "material-mirror": scene(subject=on_sphere('Material "mirror"')),
    "material-glass": scene(subject=on_sphere('Material "glass"')),
    "material-glass-rough": scene(subject=on_sphere(
        'Material "glass" "float uroughness" [0.1] "float vroughness" [0.1]')),
    "material-uber": scene(subject=on_sphere(
        'Material "uber" "rgb Kd" [0.4 0.2 0.1] "rgb Ks" [0.3 0.3 0.3] "rgb Kr" [0.1 0.1 0.1] '
        '"rgb opacity" [1 1 1]')),
    "material-substrate": scene(subject=on_sphere(
        'Material "substrate" "rgb Kd" [0.5 0.2 0.2] "rgb Ks" [0.2 0.2 0.2]')),
    "material-translucent": scene(subject=on_sphere(
        'Material "translucent" "rgb Kd" [0.3 0.3 0.3] "rgb reflect" [0.4 0.4 0.4] '
        '"rgb transmit" [0.4 0.4 0.4]')),
    "material-mix": scene(subject=on_sphere(
        'MakeNamedMaterial "red" "string type" "matte" "rgb Kd" [0.8 0.1 0.1]\n'
        'MakeNamedMaterial "shiny" "string type" "metal"\n'
        'Material "mix" "string namedmaterial1" "red" "string namedmaterial2" "shiny" '
        '"rgb amount" [0.3 0.3 0.3]')),
    "material-named": scene(subject=on_sphere(
        'MakeNamedMaterial "blue" "string type" "plastic" "rgb Kd" [0.1 0.2 0.7]\n'
        'NamedMaterial "blue"')),
    "material-disney": scene(subject=on_sphere('Material "disney"')),
    "material-fourier": scene(subject=on_sphere(
        'Material "fourier" "string bsdffile" "paint.bsdf"')),
    "material-hair": scene(subject=on_sphere('Material "hair"')),
    "material-subsurface": scene(subject=on_sphere('Material "subsurface"')),
    # Shapes.
    "shape-sphere-partial": scene(subject=shape(
        'Shape "sphere" "float radius" [0.8] "float zmin" [-0.5] "float zmax" [0.6] '
        '"float phimax" [270]')),
    "shape-disk": scene(subject=shape(
        'Shape "disk" "float radius" [0.8] "float innerradius" [0.3] "float phimax" [300]',
        transform='Translate 0 0.8 0\nRotate 20 1 0 0')),
    "shape-cylinder": scene(subject=shape(
        'Shape "cylinder" "float radius" [0.6] "float zmin" [-0.7] "float zmax" [0.7]')),
    "shape-cone": scene(subject=shape('Shape "cone" "float radius" [0.7] "float height" [1.4]',
                                      transform='Translate 0 0.05 0\nRotate -90 1 0 0')),
    "shape-paraboloid": scene(subject=shape(
        'Shape "paraboloid" "float radius" [0.7] "float zmin" [0] "float zmax" [1.4]',
        transform='Translate 0 0.05 0\nRotate -90 1 0 0')),
    "shape-hyperboloid": scene(subject=shape(
        'Shape "hyperboloid" "point p1" [0.3 -0.4 -0.7] "point p2" [0.6 0.4 0.7]')),
    "shape-trianglemesh-normals": scene(subject=shape(
        'Shape "trianglemesh" "point P" [-0.8 0 0 0.8 0 0 0 1.4 0.3] '
        '"normal N" [-0.5 0 -1 0.5 0 -1 0 0.4 -1] "integer indices" [0 1 2]',
        transform='Translate 0 0.1 0')),
    "shape-plymesh": scene(subject=shape('Shape "plymesh" "string filename" "tetra.ply"',
                                         transform='Translate 0 0.1 0')),
    "shape-loopsubdiv": scene(subject=shape(
        'Shape "loopsubdiv" "integer levels" [3] "point P" [0 0 0 1.2 0 0 0.6 0 1 0.6 1.2 0.4] '
        '"integer indices" [0 2 1 0 1 3 1 2 3 0 3 2]',
        transform='Translate -0.9 0.05 -0.3')),
    "shape-curve": scene(subject=shape(
        'Shape "curve" "point P" [0 0 0 0.3 0.5 0 -0.3 1 0 0 1.5 0] "float width" [0.1]')),
    "shape-heightfield": scene(subject=shape(
        'Shape "heightfield" "integer nu" [4] "integer nv" [3] '
        '"float Pz" [0 0.3 0.2 0 0.4 1 0.8 0.3 0 0.2 0.5 0.1]',
        transform='Translate -0.8 0.05 -0.6\nScale 1.6 1 1.2\nRotate -90 1 0 0')),
    "shape-nurbs": scene(subject=shape(
        'Shape "nurbs" "integer nu" [2] "integer nv" [2] "integer uorder" [2] '
        '"integer vorder" [2] "float uknots" [0 0 1 1] "float vknots" [0 0 1 1] '
        '"point P" [0 0 0 1 0 0 0 1 0 1 1 0]')),
    # Textures.
    "texture-checkerboard": scene(room=textured_floor(
        'Texture "t" "spectrum" "checkerboard" "float uscale" [8] "float vscale" [8] '
        '"rgb tex1" [0.8 0.2 0.1] "rgb tex2" [0.1 0.3 0.8]\n')),
    "texture-checkerboard-point-sampled": scene(room=textured_floor(
        'Texture "t" "spectrum" "checkerboard" "float uscale" [8] "float vscale" [8] '
        '"string aamode" "none"\n')),
    "texture-checkerboard-3d": scene(subject=textured_sphere(
        'Texture "t" "spectrum" "checkerboard" "integer dimension" [3] '
        '"rgb tex1" [0.9 0.9 0.9] "rgb tex2" [0.1 0.1 0.1]\n', scale=4)),
    "texture-checkerboard-spherical": scene(subject=textured_sphere(
        'Texture "t" "spectrum" "checkerboard" "string mapping" "spherical" '
        '"float uscale" [6] "float vscale" [6]\n')),
    "texture-checkerboard-cylindrical": scene(subject=textured_sphere(
        'Texture "t" "spectrum" "checkerboard" "string mapping" "cylindrical" '
        '"float uscale" [6] "float vscale" [6]\n')),
    "texture-checkerboard-planar": scene(room=textured_floor(
        'Texture "t" "spectrum" "checkerboard" "string mapping" "planar" '
        '"vector v1" [1 0 0] "vector v2" [0 0.5 1] "float udelta" [0.5]\n')),
    "texture-imagemap": scene(room=textured_floor(
        f'Texture "t" "spectrum" "imagemap" "string filename" "{IMAGES}" '
        '"float uscale" [2] "float vscale" [2]\n')),
    "texture-imagemap-trilinear": scene(room=textured_floor(
        f'Texture "t" "spectrum" "imagemap" "string filename" "{IMAGES}" '
        '"bool trilinear" "true" "float uscale" [4] "float vscale" [4]\n')),
    "texture-imagemap-float": scene(room=textured_floor(
        f'Texture "r" "float" "imagemap" "string filename" "{IMAGES}"\n',
        kd='"rgb Kd" [0.3 0.3 0.3] "texture roughness" "r"').replace('Material "matte"', 'Material "plastic"')),
    "texture-dots": scene(room=textured_floor(
        'Texture "t" "spectrum" "dots" "float uscale" [10] "float vscale" [10] '
        '"rgb inside" [0.9 0.1 0.1] "rgb outside" [0.3 0.3 0.3]\n')),
    "texture-bilerp": scene(room=textured_floor(
        'Texture "t" "spectrum" "bilerp" "rgb v00" [1 0 0] "rgb v01" [0 1 0] '
        '"rgb v10" [0 0 1] "rgb v11" [1 1 1]\n')),
    "texture-constant": scene(room=textured_floor(
        'Texture "t" "spectrum" "constant" "rgb value" [0.2 0.6 0.3]\n')),
    "texture-scale": scene(room=textured_floor(
        'Texture "c" "spectrum" "checkerboard" "float uscale" [4] "float vscale" [4]\n'
        'Texture "t" "spectrum" "scale" "texture tex1" "c" "rgb tex2" [0.9 0.5 0.2]\n')),
    "texture-mix": scene(room=textured_floor(
        'Texture "a" "float" "fbm"\n'
        'Texture "t" "spectrum" "mix" "rgb tex1" [0.8 0.1 0.1] "rgb tex2" [0.1 0.1 0.8] '
        '"texture amount" "a"\n')),
    "texture-uv": scene(room=textured_floor('Texture "t" "spectrum" "uv"\n')),
    "texture-fbm": scene(subject=textured_sphere(
        'Texture "t" "spectrum" "fbm" "integer octaves" [6]\n',
        scale=3)),
    "texture-wrinkled": scene(subject=textured_sphere(
        'Texture "t" "spectrum" "wrinkled" "float roughness" [0.6]\n',
        scale=3)),
    "texture-windy": scene(room=textured_floor(
        'Texture "t" "spectrum" "windy"\n')),
    "texture-marble": scene(subject=textured_sphere(
        'Texture "t" "spectrum" "marble" "float scale" [3] "float variation" [0.4]\n')),
    "texture-bump": scene(subject=textured_sphere(
        'Texture "b" "float" "wrinkled"\n'
        'Texture "bs" "float" "scale" "texture tex1" "b" "float tex2" [0.05]\n',
        material='Material "plastic" "rgb Kd" [0.4 0.4 0.6] "texture bumpmap" "bs"',
        scale=3)),
    "texture-roughness": scene(room=textured_floor(
        'Texture "r" "float" "checkerboard" "float uscale" [6] "float vscale" [6] '
        '"float tex1" [0.01] "float tex2" [0.5]\n',
        kd='"rgb Kd" [0.1 0.1 0.1] "rgb Ks" [0.7 0.7 0.7] "texture roughness" "r"'
        ).replace('Material "matte"', 'Material "plastic"')),
    "texture-ptex": scene(room=textured_floor(
        'Texture "t" "spectrum" "ptex" "string filename" "a.ptx"\n')),
    # Instancing.
    "instance-objects": scene(subject=(
        'ObjectBegin "knot"\nMaterial "plastic" "rgb Kd" [0.2 0.5 0.3]\n'
        'Shape "sphere" "float radius" [0.4]\n'
        'Shape "cylinder" "float radius" [0.15] "float zmin" [0] "float zmax" [0.9]\nObjectEnd\n'
        'AttributeBegin\nTranslate -0.9 0.4 0\nObjectInstance "knot"\nAttributeEnd\n'
        'AttributeBegin\nTranslate 0.9 0.4 0\nRotate -60 1 0 0\nObjectInstance "knot"\n'
        'AttributeEnd\nAttributeBegin\nTranslate 0 0.6 -1\nScale 0.6 0.6 0.6\n'
        'ObjectInstance "knot"\nAttributeEnd\n')),
    # Integrators.
    "integrator-path": scene(integrator='Integrator "path" "integer maxdepth" [4]\n'),
    "integrator-directlighting": scene(integrator='Integrator "directlighting"\n'),
    "integrator-bdpt": scene(integrator='Integrator "bdpt"\n'),
    "medium-homogeneous": scene(before='MakeNamedMedium "fog" "string type" "homogeneous"\n'
                                'MediumInterface "" "fog"\n'),
}

# The scenes parallax refuses, and the words each refusal must contain.
REFUSED = {
    "camera-realistic": 'only "perspective", "orthographic" and "environment" cameras',
    "sampler-sobol": 'sampler "sobol" is not supported',
    "sampler-maxmindist": 'sampler "maxmindist" is not supported',
    "material-disney": 'unsupported material "disney"',
    "material-fourier": 'unsupported material "fourier"',
    "material-hair": 'unsupported material "hair"',
    "material-subsurface": 'unsupported material "subsurface"',
    "shape-curve": 'unsupported shape "curve"',
    "shape-nurbs": 'unsupported shape "nurbs"',
    "texture-ptex": '"ptex"',
    "integrator-directlighting": 'only the "whitted" and "path" integrators',
    "integrator-bdpt": 'only the "whitted" and "path" integrators',
    "medium-homogeneous": 'unsupported directive "MakeNamedMedium"',
}

TETRA_PLY = """ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
element face 4
property list uchar int vertex_indices
end_header
-0.7 0 -0.4
0.7 0 -0.4
0 0 0.8
0 1.3 0
3 0 1 3
3 1 2 3
3 2 0 3
3 0 2 1
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbrt", help="pbrt-v3's executable: render the references")
    args = ap.parse_args()
    os.makedirs(os.path.join(HERE, "scenes"), exist_ok=True)
    with open(os.path.join(HERE, "scenes", "tetra.ply"), "w") as f:
        f.write(TETRA_PLY)
    manifest = []
    for name, text in FEATURES.items():
        head = f"# {name}: one feature of pbrt-v3's format (tests/data/pbrt-features/make.py)\n"
        path = os.path.join(HERE, "scenes", f"{name}.pbrt")
        with open(path, "w") as f:
            f.write(head + text)
        entry = {"name": name}
        if name in REFUSED:
            entry["refused"] = REFUSED[name]
        manifest.append(entry)
        if args.pbrt and name not in REFUSED:
            render(args.pbrt, name)
    with open(os.path.join(HERE, "features.json"), "w") as f:
        json.dump(manifest, f, indent=1)
        f.write("\n")


def render(pbrt, name):
    os.makedirs(os.path.join(HERE, "pbrt-v3"), exist_ok=True)
    out = os.path.join(HERE, "pbrt-v3", f"{name}.exr")
    scene_file = os.path.join(HERE, "scenes", f"{name}.pbrt")
    run = subprocess.run([pbrt, "--quiet", "--nthreads", "2", "--outfile", out, scene_file],
                         check=True, capture_output=True, text=True)
    if run.stderr:
        lines = run.stderr.splitlines()
        print(f"{name}: pbrt-v3 said ({len(lines)} lines): {lines[0]}")


if __name__ == "__main__":
    main()
