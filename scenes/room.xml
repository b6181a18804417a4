<scene version="3.0.0">
    <!-- Second scene: a closed box-like room seen through a thin lens (focused on the
         sphere left of centre), lit by one small spherical light below the ceiling.
         Unlike the default scene it has no noise-free background: every pixel sees a lit,
         shadowed or textured surface. -->
    <default name="res" value="512"/>
    <default name="spp" value="64"/>

    <integrator type="direct">
        <integer name="emitter_samples" value="1"/>
        <integer name="bsdf_samples" value="0"/>
    </integrator>

    <sensor type="thinlens">
        <float name="fov" value="55"/>
        <float name="aperture_radius" value="0.06"/>
        <float name="focus_distance" value="4.1"/>
        <transform name="to_world">
            <lookat origin="0, 1.4, 2.8" target="0, 0.9, -3" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <string name="pixel_format" value="rgb"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="sphere" id="light">
        <point name="center" x="-0.4" y="2.6" z="1.0"/>
        <float name="radius" value="0.12"/>
        <emitter type="area"><rgb name="radiance" value="600"/></emitter>
    </shape>

    <!-- The room: an inward-facing box, 4 x 3 x 6.5. -->
    <shape type="cube" id="room">
        <boolean name="flip_normals" value="true"/>
        <transform name="to_world">
            <scale x="2" y="1.5" z="3.25"/>
            <translate y="1.5" z="-0.25"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.68, 0.62"/></bsdf>
    </shape>
    <!-- Coloured panels on the side walls. -->
    <shape type="rectangle" id="left_panel">
        <transform name="to_world">
            <scale x="1.2" y="0.8"/>
            <rotate y="1" angle="90"/>
            <translate x="-1.99" y="1.4" z="-1.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.2, 0.15"/></bsdf>
    </shape>
    <shape type="rectangle" id="right_panel">
        <transform name="to_world">
            <scale x="1.2" y="0.8"/>
            <rotate y="1" angle="-90"/>
            <translate x="1.99" y="1.4" z="-1.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.15, 0.45, 0.7"/></bsdf>
    </shape>

    <!-- A checkered rug: texture edges, sharp near the focal plane, blurred elsewhere. -->
    <shape type="rectangle" id="rug">
        <transform name="to_world">
            <scale x="1.1" y="0.8"/>
            <rotate x="1" angle="-90"/>
            <translate x="-0.3" y="0.005" z="-1.1"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.1, 0.1, 0.12"/>
                <rgb name="color1" value="0.75, 0.7, 0.5"/>
                <transform name="to_uv"><scale x="8" y="6"/></transform>
            </texture>
        </bsdf>
    </shape>

    <shape type="sphere" id="focus_sphere">
        <point name="center" x="-0.55" y="0.4" z="-1.2"/>
        <float name="radius" value="0.4"/>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.15"/>
            <rgb name="diffuse_reflectance" value="0.2, 0.3, 0.75"/>
        </bsdf>
    </shape>
    <shape type="cube" id="far_box">
        <transform name="to_world">
            <scale x="0.35" y="0.6" z="0.35"/>
            <rotate y="1" angle="25"/>
            <translate x="0.95" y="0.6" z="-2.6"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.75, 0.6"/></bsdf>
    </shape>
    <shape type="sphere" id="near_sphere">
        <point name="center" x="0.75" y="0.3" z="1.2"/>
        <float name="radius" value="0.3"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.45, 0.1"/></bsdf>
    </shape>
</scene>
