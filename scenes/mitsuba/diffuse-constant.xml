<?xml version="1.0" encoding="utf-8"?>
<!-- A diffuse plane under a constant environment: every plane pixel is ρ·L. -->
<scene version="2.1.0">
    <default name="spp" value="16"/>
    <default name="width" value="64"/>
    <default name="height" value="48"/>

    <integrator type="direct"/>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="0, 3, 3" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
        </film>
    </sensor>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="4" y="4" z="1"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.4, 0.6"/>
        </bsdf>
    </shape>

    <emitter type="constant">
        <spectrum name="radiance" value="1.5"/>
    </emitter>
</scene>
