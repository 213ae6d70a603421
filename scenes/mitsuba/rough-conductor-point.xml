<?xml version="1.0" encoding="utf-8"?>
<!-- A rough-conductor plane and sphere under a point light (direct lighting). -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="128"/>
    <default name="height" value="96"/>

    <integrator type="direct"/>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 2.5, 4.5" target="0, 0.4, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
            <rfilter type="gaussian">
                <float name="stddev" value="0.5"/>
            </rfilter>
        </film>
    </sensor>

    <bsdf type="roughconductor" id="plate">
        <string name="distribution" value="beckmann"/>
        <float name="alpha" value="0.25"/>
        <rgb name="eta" value="0.2, 0.92, 1.1"/>
        <rgb name="k" value="3.91, 2.45, 2.14"/>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <ref id="plate"/>
    </shape>

    <shape type="sphere">
        <point name="center" x="0" y="0.7" z="0"/>
        <float name="radius" value="0.7"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.3"/>
            <rgb name="eta" value="1.66, 0.88, 0.52"/>
            <rgb name="k" value="9.22, 6.27, 4.84"/>
        </bsdf>
    </shape>

    <emitter type="point">
        <point name="position" x="0.5" y="3" z="-1.5"/>
        <rgb name="intensity" value="15, 15, 15"/>
    </emitter>
</scene>
