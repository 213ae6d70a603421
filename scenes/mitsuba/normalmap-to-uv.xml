<?xml version="1.0" encoding="utf-8"?>
<!-- A normal-mapped rough silver plane whose bitmap is flipped, turned 30° and offset by
     its to_uv: 16 blocks of 10°–18° tilts, each its own brightness under a directional
     light, so a mis-placed map shows. Direct lighting. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="128"/>
    <default name="height" value="96"/>

    <integrator type="direct"/>

    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="0, 6, 0" target="0, 0, 0" up="0, 0, -1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="2.5"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="normalmap">
            <texture type="bitmap" name="normalmap">
                <string name="filename" value="normalmap-tilts.exr"/>
                <boolean name="raw" value="true"/>
                <transform name="to_uv">
                    <scale x="2" y="-2"/>
                    <rotate z="1" angle="30"/>
                    <translate x="0.3" y="2"/>
                </transform>
            </texture>
            <bsdf type="roughconductor">
                <string name="material" value="Ag"/>
                <float name="alpha" value="0.15"/>
            </bsdf>
        </bsdf>
    </shape>

    <emitter type="directional">
        <vector name="direction" x="-0.25" y="-1" z="0.3"/>
        <rgb name="irradiance" value="3, 3, 3"/>
    </emitter>

    <emitter type="constant">
        <rgb name="radiance" value="0.1, 0.1, 0.1"/>
    </emitter>
</scene>
