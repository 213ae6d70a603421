<?xml version="1.0" encoding="utf-8"?>
<!-- A scratched aluminium plane under a point light, seen at 45°: the glints BSDF of the
     Mitsuba plugin (docs/mitsuba-plugin.md) and, with -D bsdf=normalmap, Mitsuba's own
     normalmap + roughconductor over the same map at the same roughness (alpha = sigma_r·√2;
     with -D integrator=path -D rfilter=gaussian: Mitsuba's Gaussian of 0.5 px, the pixel
     footprint glints_path gives the glints BSDF under a box filter). -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="width" value="128"/>
    <default name="height" value="96"/>
    <default name="bsdf" value="glints"/>
    <default name="method" value="auto"/>
    <default name="tiling" value="1"/>
    <default name="integrator" value="glints_path"/>
    <default name="rfilter" value="box"/>

    <integrator type="$integrator">
        <integer name="max_depth" value="2"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 2.2, 2.2" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
            <rfilter type="$rfilter"/>
        </film>
    </sensor>

    <bsdf type="glints" id="glints">
        <string name="normalmap" value="glints-plane/scratches.exr"/>
        <float name="alpha" value="0.02"/>
        <string name="material" value="Al"/>
        <float name="tiling" value="$tiling"/>
        <string name="method" value="$method"/>
    </bsdf>

    <bsdf type="normalmap" id="normalmap">
        <texture type="bitmap" name="normalmap">
            <string name="filename" value="glints-plane/scratches.exr"/>
            <boolean name="raw" value="true"/>
            <transform name="to_uv">
                <scale value="$tiling"/>
            </transform>
        </texture>
        <bsdf type="roughconductor">
            <float name="alpha" value="0.02"/>
            <string name="material" value="Al"/>
        </bsdf>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
        </transform>
        <ref id="$bsdf"/>
    </shape>

    <emitter type="point">
        <point name="position" x="0" y="2" z="-2"/>
        <rgb name="intensity" value="10, 10, 10"/>
    </emitter>
</scene>
