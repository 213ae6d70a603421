<?xml version="1.0" encoding="utf-8"?>
<!-- Path traced under a lat-long sky: OBJ meshes (scripts/make_mitsuba_assets.py) - a
     normal-mapped rough gold torus, a rough-plastic pebble, a diffuse cylinder and a
     rough-plastic ground disk. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="160"/>
    <default name="height" value="120"/>
    <default name="max_depth" value="5"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0.4, 1.6, 3.4" target="0, 0.35, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
            <string name="pixel_format" value="rgb"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>

    <shape type="obj">
        <string name="filename" value="envmap-objs/ground.obj"/>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.3"/>
            <rgb name="diffuse_reflectance" value="0.45, 0.42, 0.38"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="envmap-objs/torus.obj"/>
        <transform name="to_world">
            <rotate x="1" angle="-60"/>
            <translate x="0" y="0.55" z="0"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="normalmap">
                <texture type="bitmap" name="normalmap">
                    <string name="filename" value="envmap-objs/bumps.exr"/>
                    <boolean name="raw" value="true"/>
                    <transform name="to_uv">
                        <scale x="1" y="-2"/>
                    </transform>
                </texture>
                <bsdf type="roughconductor">
                    <string name="material" value="Au"/>
                    <float name="alpha" value="0.12"/>
                </bsdf>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="envmap-objs/pebble.obj"/>
        <transform name="to_world">
            <translate x="-1.05" y="0.3" z="0.35"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <rgb name="diffuse_reflectance" value="0.15, 0.45, 0.25"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="envmap-objs/cylinder.obj"/>
        <transform name="to_world">
            <translate x="1.05" y="0" z="-0.3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.75, 0.72, 0.7"/>
        </bsdf>
    </shape>

    <emitter type="envmap">
        <string name="filename" value="envmap-objs/sky.exr"/>
    </emitter>
</scene>
