<?xml version="1.0" encoding="UTF-8"?>
<!-- Apache Jena Fuseki (TDB2), the second SPARQL 1.1 server of the graph store's conformance suite
     (tests/backend/fuseki.py resolves this project's classpath from Maven Central once, cached in
     ~/.m2, the classpath in ~/.cache/campata, and runs org.apache.jena.fuseki.main.cmds.FusekiMainCmd
     with it). Jena 5.6.0 is the newest that runs on Java 17. -->
<project xmlns="http://maven.apache.org/POM/4.0.0">
  <modelVersion>4.0.0</modelVersion>
  <groupId>org.campata.tests</groupId>
  <artifactId>fuseki-server</artifactId>
  <version>1</version>
  <packaging>pom</packaging>
  <dependencies>
    <dependency>
      <groupId>org.apache.jena</groupId>
      <artifactId>jena-fuseki-main</artifactId>
      <version>5.6.0</version>
    </dependency>
    <dependency>
      <!-- Fuseki's own logging, as in its distribution (an optional dependency of jena-fuseki-main). -->
      <groupId>org.apache.logging.log4j</groupId>
      <artifactId>log4j-slf4j2-impl</artifactId>
      <version>2.25.2</version>
    </dependency>
  </dependencies>
</project>
