<?xml version="1.0" encoding="utf-8"?>
<!-- Control: a smooth (delta) conductor plane and sphere under a constant environment. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="128"/>
    <default name="height" value="96"/>

    <integrator type="direct"/>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 2.5, 4.5" target="0, 0.4, 0" up="0, 1, 0"/>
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
            <scale value="3"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="conductor">
            <rgb name="eta" value="0.2, 0.92, 1.1"/>
            <rgb name="k" value="3.91, 2.45, 2.14"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0" y="0.7" z="0"/>
        <float name="radius" value="0.7"/>
        <bsdf type="twosided">
            <bsdf type="conductor">
                <string name="material" value="none"/>
            </bsdf>
        </bsdf>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.8, 0.9, 1.0"/>
    </emitter>
</scene>
