<?xml version="1.0" encoding="UTF-8"?>
<!-- The glove's Java client: a small library written from docs/protocol.md alone.
     Build outputs go to build/clients/java at the repository root (never into the source tree).
       mvn -q dependency:go-offline   once, online (clients/clients.mk does it when ~/.m2 lacks them)
       mvn -o -q test                 then offline -->
<project xmlns="http://maven.apache.org/POM/4.0.0"
         xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
         xsi:schemaLocation="http://maven.apache.org/POM/4.0.0 http://maven.apache.org/xsd/maven-4.0.0.xsd">
  <modelVersion>4.0.0</modelVersion>

  <groupId>org.glove</groupId>
  <artifactId>glove-client</artifactId>
  <version>1.0.0</version>
  <packaging>jar</packaging>
  <name>glove-client</name>
  <description>Java client for the flex-sensor glove (serial protocol v1)</description>

  <properties>
    <maven.compiler.release>11</maven.compiler.release>
    <project.build.sourceEncoding>UTF-8</project.build.sourceEncoding>
    <jserialcomm.version>2.11.0</jserialcomm.version>
    <junit.version>5.10.2</junit.version>
    <!-- The repository root: tests read docs/protocol/vectors.json and may start the emulator. -->
    <glove.root>${project.basedir}/../..</glove.root>
  </properties>

  <dependencies>
    <dependency>
      <groupId>com.fazecast</groupId>
      <artifactId>jSerialComm</artifactId>
      <version>${jserialcomm.version}</version>
    </dependency>
    <dependency>
      <groupId>org.junit.jupiter</groupId>
      <artifactId>junit-jupiter</artifactId>
      <version>${junit.version}</version>
      <scope>test</scope>
    </dependency>
    <dependency>
      <groupId>com.google.code.gson</groupId>
      <artifactId>gson</artifactId>
      <version>2.10.1</version>
      <scope>test</scope>
    </dependency>
  </dependencies>

  <build>
    <directory>${glove.root}/build/clients/java</directory>
    <plugins>
      <plugin>
        <groupId>org.apache.maven.plugins</groupId>
        <artifactId>maven-compiler-plugin</artifactId>
        <version>3.13.0</version>
      </plugin>
      <plugin>
        <groupId>org.apache.maven.plugins</groupId>
        <artifactId>maven-resources-plugin</artifactId>
        <version>3.3.1</version>
      </plugin>
      <plugin>
        <groupId>org.apache.maven.plugins</groupId>
        <artifactId>maven-jar-plugin</artifactId>
        <version>3.4.1</version>
      </plugin>
      <plugin>
        <groupId>org.apache.maven.plugins</groupId>
        <artifactId>maven-surefire-plugin</artifactId>
        <version>3.2.5</version>
        <configuration>
          <systemPropertyVariables>
            <glove.root>${glove.root}</glove.root>
          </systemPropertyVariables>
          <trimStackTrace>true</trimStackTrace>
        </configuration>
        <dependencies>
          <!-- Named here so that dependency:go-offline fetches it: surefire would otherwise
               resolve its JUnit 5 provider only when the tests first run, and fail offline. -->
          <dependency>
            <groupId>org.apache.maven.surefire</groupId>
            <artifactId>surefire-junit-platform</artifactId>
            <version>3.2.5</version>
          </dependency>
        </dependencies>
      </plugin>
    </plugins>
  </build>
</project>
