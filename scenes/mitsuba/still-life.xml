<?xml version="1.0" encoding="utf-8"?>
<!-- A still life as scenes from outside are written, the scene of the setup benchmark
     (docs/PERFORMANCE.md, "Setup"): eleven OBJ meshes (envmap-objs.xml's, placed again) on
     a rough-plastic floor under the lat-long sky; a pair of normal-mapped rough gold rings
     sharing one BSDF; six roughplastic BSDFs in three parameter sets (distribution, alpha,
     IOR), which differ in colour only within a set; a rough copper and two diffuse
     cylinders. Path traced, depth 6. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="width" value="100"/>
    <default name="height" value="100"/>
    <default name="max_depth" value="6"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="42"/>
        <transform name="to_world">
            <lookat origin="0, 2.4, 4.2" target="0, 0.3, 0" up="0, 1, 0"/>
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

    <bsdf type="twosided" id="gold">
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

    <!-- The floor: parameter set A (Beckmann, alpha 0.3, the default IORs). -->
    <shape type="obj">
        <string name="filename" value="envmap-objs/ground.obj"/>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.3"/>
            <rgb name="diffuse_reflectance" value="0.45, 0.42, 0.38"/>
        </bsdf>
    </shape>

    <!-- The pair of glint rings, lying on the floor. -->
    <shape type="obj">
        <string name="filename" value="envmap-objs/torus.obj"/>
        <transform name="to_world">
            <scale value="0.6"/>
            <translate x="-0.55" y="0.132" z="0.45"/>
        </transform>
        <ref id="gold"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="envmap-objs/torus.obj"/>
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate y="1" angle="35"/>
            <translate x="0.45" y="0.132" z="0.75"/>
        </transform>
        <ref id="gold"/>
    </shape>

    <!-- A standing ring: parameter set C (Beckmann, alpha 0.1, int_ior 1.6, nonlinear). -->
    <shape type="obj">
        <string name="filename" value="envmap-objs/torus.obj"/>
        <transform name="to_world">
            <scale value="0.7"/>
            <rotate x="1" angle="90"/>
            <translate x="0" y="0.69" z="-1.1"/>
        </transform>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.1"/>
            <float name="int_ior" value="1.6"/>
            <boolean name="nonlinear" value="true"/>
            <rgb name="diffuse_reflectance" value="0.8, 0.55, 0.2"/>
        </bsdf>
    </shape>

    <!-- Pebbles: sets B (GGX, alpha 0.15, the default IORs), B, A and C. -->
    <shape type="obj">
        <string name="filename" value="envmap-objs/pebble.obj"/>
        <transform name="to_world">
            <translate x="-1.3" y="0.3" z="-0.2"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <rgb name="diffuse_reflectance" value="0.15, 0.45, 0.25"/>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="envmap-objs/pebble.obj"/>
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate y="1" angle="70"/>
            <translate x="1.3" y="0.18" z="0.1"/>
        </transform>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <rgb name="diffuse_reflectance" value="0.7, 0.2, 0.15"/>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="envmap-objs/pebble.obj"/>
        <transform name="to_world">
            <scale value="0.45"/>
            <translate x="-0.2" y="0.144" z="1.45"/>
        </transform>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.3"/>
            <rgb name="diffuse_reflectance" value="0.2, 0.3, 0.7"/>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="envmap-objs/pebble.obj"/>
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate y="1" angle="-40"/>
            <translate x="0.9" y="0.16" z="-0.6"/>
        </transform>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.1"/>
            <float name="int_ior" value="1.6"/>
            <boolean name="nonlinear" value="true"/>
            <rgb name="diffuse_reflectance" value="0.85, 0.8, 0.3"/>
        </bsdf>
    </shape>

    <!-- Cylinders at the back: rough copper and two diffuse. -->
    <shape type="obj">
        <string name="filename" value="envmap-objs/cylinder.obj"/>
        <transform name="to_world">
            <translate x="-1.2" y="0" z="-1.5"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Cu"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="envmap-objs/cylinder.obj"/>
        <transform name="to_world">
            <scale x="0.8" y="1.4" z="0.8"/>
            <translate x="1.5" y="0" z="-1.6"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.75, 0.72, 0.7"/>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="envmap-objs/cylinder.obj"/>
        <transform name="to_world">
            <scale x="0.6" y="0.5" z="0.6"/>
            <translate x="-2.0" y="0" z="0.6"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.3, 0.3, 0.32"/>
        </bsdf>
    </shape>

    <emitter type="envmap">
        <string name="filename" value="envmap-objs/sky.exr"/>
    </emitter>
</scene>
