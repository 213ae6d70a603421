<?xml version="1.0" encoding="utf-8"?>
<!-- Diffuse-heavy plastics, path traced: a rough-plastic floor and box, a smooth-plastic
     and a diffuse sphere under a constant sky and a rectangle light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="96"/>
    <default name="height" value="72"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 2.2, 5" target="0, 0.5, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="4"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.2"/>
            <rgb name="diffuse_reflectance" value="0.7, 0.7, 0.65"/>
        </bsdf>
    </shape>

    <shape type="cube">
        <transform name="to_world">
            <scale x="0.6" y="0.6" z="0.6"/>
            <rotate y="1" angle="30"/>
            <translate x="-1.1" y="0.6" z="-0.4"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.1"/>
            <float name="int_ior" value="1.6"/>
            <boolean name="nonlinear" value="true"/>
            <rgb name="diffuse_reflectance" value="0.8, 0.5, 0.25"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.4" y="0.6" z="0.3"/>
        <float name="radius" value="0.6"/>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.25, 0.45, 0.8"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="1.6" y="0.45" z="-0.6"/>
        <float name="radius" value="0.45"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.8, 0.8, 0.8"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="1" y="0.6" z="1"/>
            <rotate x="1" angle="90"/>
            <translate x="0.5" y="3.5" z="1"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="6, 6, 6"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.3, 0.35, 0.4"/>
    </emitter>
</scene>
